"""PalmRoll-v0: roll a prism on the palm-up hand from one resting face to another."""

from __future__ import annotations

from typing import Any, ClassVar

from palm_roll_env.prism import PrismSpec
from palm_roll_env.randomization import Variation
from palm_roll_env.roll_env import RollEnv
from palm_roll_env.roll_plan import RollDirection, default_start_spot

__all__ = ["PalmRollEnv"]

#: Default seeded perturbation of the starting pose: drop-spot shift (m) and turn (rad).
DROP_JITTER = 0.002
ANGLE_JITTER = 0.02


class PalmRollEnv(RollEnv):
    """
    ## Description

    The palm half of the paper "Dexterous Manipulation Using Both Palm and Fingers": a
    simulated Shadow Dexterous Hand, held palm-up by a 6-DOF arm mount, carries a prism that
    rests on one of its faces at a spot of the palm. By tilting the palm about the hand x-axis
    the prism is rolled face over face toward the fingertips (hand +z; toward the wrist when
    the roll's plan says so) and must come to rest on the target face, still on the hand. The
    paper's energy-based controller solves it with one tilt per contact cycle
    (``controllers.PalmExpert`` through the per-step ``"tilt"`` action,
    ``controllers.cycle_expert.CycleExpert`` through the ``"cycle"`` action); RL baselines learn
    it through either.

    Frames: the hand frame has its origin at the centre of the palm surface, x across the palm
    (thumb side), y the palm normal, z toward the fingertips. The prism's joining edges lie
    along its own x, aligned with the hand's x, so rolling is planar in the hand's y-z plane.
    ``env.unwrapped.faces`` lists the resting faces in rolling order: rolling toward +z from
    face i lands on face i + 1 (mod n).

    ## Action Space

    A ``Box(-1, 1, float32)``. Three modes (``action_mode``); in ``"tilt"`` and ``"full"`` the
    action is mapped linearly onto each actuator's control range (``ctrl = mid + a *
    half_range``) and held for one env step (``frame_skip`` physics steps):

    ``"tilt"`` (default) -- shape (1,):

    | Num | Action                           | Min | Max | Actuator       | Unit                      |
    |-----|----------------------------------|-----|-----|----------------|---------------------------|
    | 0   | palm tilt theta about hand x     | -1  | 1   | A_mount_tilt   | rad (target, rate-limited) |

    The commanded tilt moves toward the action's target by at most ``max_tilt_rate`` rad/s
    (a step change would slam the palm and throw the object), in both modes; every other
    actuator holds the palm-up pose. ``env.unwrapped.tilt_action(theta)`` gives the action for
    a tilt in rad, in either mode. Entries beyond [-1, 1] are clipped; a NaN or infinite entry
    raises ValueError naming it.

    ``"full"`` -- shape (26,): the position targets of every actuator, in this order:

    | Num   | Action                                         | Actuators                         | Unit      |
    |-------|------------------------------------------------|-----------------------------------|-----------|
    | 0-2   | arm mount position along world x, y, z         | A_mount_x, A_mount_y, A_mount_z   | m         |
    | 3     | mount yaw about world z                        | A_mount_yaw                       | rad       |
    | 4     | mount roll about the forearm axis (pi: palm down) | A_mount_roll                   | rad       |
    | 5     | mount tilt about hand x                        | A_mount_tilt                      | rad       |
    | 6-7   | wrist deviation, flexion                       | A_WRJ2, A_WRJ1                    | rad       |
    | 8-10  | first finger abduction, J3, J2+J1              | A_FFJ4, A_FFJ3, A_FFJ0            | rad       |
    | 11-13 | middle finger                                  | A_MFJ4, A_MFJ3, A_MFJ0            | rad       |
    | 14-16 | ring finger                                    | A_RFJ4, A_RFJ3, A_RFJ0            | rad       |
    | 17-20 | little finger metacarpal, abduction, J3, J2+J1 | A_LFJ5, A_LFJ4, A_LFJ3, A_LFJ0    | rad       |
    | 21-25 | thumb                                          | A_THJ5 ... A_THJ1                 | rad       |

    The control ranges are the joint ranges of ``assets/README.md``; the J0 actuators drive a
    finger's J2, which its J1 follows.

    ``"cycle"`` -- shape (1,): the palm tilt for the coming contact cycle, the paper's interface
    ("only sent one command to the robotic hand per contact cycle"). ``a`` in [-1, 1] commands
    ``theta = lo + (a + 1) / 2 (hi - lo)`` with ``(lo, hi) = CYCLE_TILT_RANGE`` = (0, 60 deg)
    (``env.unwrapped.cycle_tilt(a)``; clipped; NaN raises ValueError); cycles roll toward the
    fingertips only (a roll the plan sends toward the wrist needs the ``"tilt"`` mode). One
    ``step`` runs env steps of the tilt mode with that target (the same
    ``max_tilt_rate`` limit) until the cycle ends, judged on the true state after each env step,
    first rule that holds:

    1. the episode terminates (success, object lost, simulation diverged);
    2. the centre of mass passes the vertical through the next pivot -- ``r1`` of the cycle's
       face, along the horizontal of hand +z, by 0.1 mm (``CYCLE_APEX_MARGIN``): the object
       is past the apex, a new contact cycle starts, the cycle's face becomes the next one;
    3. it passes back over the face's other end ``r0`` (rolling toward the wrist): the face
       before becomes the cycle's face;
    4. the palm has reached the commanded tilt and the object has since been at rest on the
       hand (the speeds of success 1) for 0.2 s: the cycle's face becomes the resting face;
    5. the cycle has run ``cycle_max_steps`` env steps (300, 3 s at the default frame skip).

    The env's cycle face starts at ``initial_face``; ``info["cycle_face"]`` carries it. The
    episode is truncated (``truncated=True``) once its env steps reach ``cycle_step_limit``
    (500: the 5 s that ``max_episode_steps`` gives the tilt mode), whichever cycle is under way;
    the registered ``max_episode_steps`` (500 steps, here cycles) then never binds before.

    ``env.unwrapped.tilt_action(theta)`` gives the action for a tilt in rad, in every mode.

    ## Observation Space

    A ``Dict`` in the goal-conditioned layout of the Shadow Hand manipulation environments.
    It holds what a vision sensor and the hand's encoders give -- never the simulator's true
    object state (that is in ``info``).

    ``observation`` -- shape (3k + 61,), k = ``vision_vertices``:

    | Num            | Observation                                            | Unit  |
    |----------------|--------------------------------------------------------|-------|
    | 0 .. 3k-1      | world (x, y, z) of the k tracked object corners, noisy  | m     |
    | 3k .. 3k+23    | hand joint positions, WRJ2 .. THJ1 (constants.HAND_JOINTS) | rad |
    | 3k+24 .. 3k+47 | hand joint velocities, same order                      | rad/s |
    | 3k+48 .. 3k+53 | arm mount joint positions (constants.ARM_JOINTS)       | m, rad |
    | 3k+54 .. 3k+56 | world position of the palm-surface centre (hand frame origin) | m |
    | 3k+57 .. 3k+60 | world orientation of the hand frame, quaternion (w, x, y, z) | - |

    Corner j of the block is ``env.unwrapped.prior.tracked_corners[j]`` in the object frame;
    each coordinate carries Gaussian noise of standard deviation ``vision_noise_std``.
    :func:`palm_roll_env.vision.estimate_pose` turns the block into a pose estimate.

    In ``"cycle"`` mode the vector has 3k more entries at its end, ``3k+61 .. 6k+60``: the
    corners' finite-difference velocity ``(vision - vision one env step before) / dt`` (m/s;
    block ``vision_velocity`` of ``env.unwrapped.observation_layout``), the velocity at the
    cycle's start that eq. 5's energy needs; it is what the sensor's last two frames give,
    noise included (zeros after a reset, when the object rests).

    ``achieved_goal`` -- (cos a, sin a) of the object's roll angle a about the hand x-axis,
    estimated from the vision block (with ``vision_noise_std=0`` the block's fit is the
    object's own orientation, which the env then reads directly: the same angle to rounding,
    about 1e-16). ``desired_goal`` -- (cos, sin) of the roll angle at which
    the target face rests on the palm (``PrismSpec.resting_orientation(target_face)``).

    ## Rewards

    The reward is the sum of three terms, each also in ``info``, and :meth:`compute_reward`
    reproduces it from (achieved_goal, desired_goal, info) for hindsight relabelling. With
    delta the angle between the goals (rad, in [0, pi]):

    - ``reward_distance`` = -0.002 delta / pi: dense progress of the roll toward the target
      face, small enough that a whole episode of it (at most 1 over 500 steps) costs less
      than losing the object;
    - ``reward_success`` = 10 when delta < ``GOAL_TOLERANCE`` (0.35 rad) and the object is at
      rest (``info["at_rest"]``) and not lost -- in practice on the step that succeeds;
    - ``reward_drop`` = -10 on the step the object is lost (``info["dropped"]``).

    The reward uses the observed (noisy) goal, as a learner would; success is judged on the
    true state.

    ``reward_type`` chooses among three rewards (``RewardType``); every one keeps the three
    keys in ``info`` and ``compute_reward`` reproduces it:

    - ``"default"``: the sum above;
    - ``"sparse"``: ``reward_success + reward_drop`` (``reward_distance`` is 0);
    - ``"dense"``: the sparse terms plus ``reward_shaping`` = gamma Phi(s') - Phi(s), shaping by
      a potential (Ng, Harada and Russell, ICML 1999: it leaves the optimal policies of the
      sparse reward unchanged) on the remaining roll angle, ``Phi = -2 delta / pi``
      (``SHAPING_WEIGHT``; ``env.unwrapped.potential(achieved, desired)``), gamma =
      ``reward_gamma`` (0.99; give the learner's discount). s is the state at the start of the
      step: ``info["previous_achieved_goal"]`` carries its achieved goal, so that hindsight
      relabelling recomputes the shaping for another desired goal (keep the infos:
      ``HerReplayBuffer(copy_info_dict=True)``). delta is the shortest angle between the
      goals, which falls monotonically along rolls of up to half a turn (the cube's two-face
      roll); Phi of a terminal state is not set to 0.

    In ``"cycle"`` mode a transition's reward is that of its last env step, with ``s`` its
    first state (so the shaping of the whole cycle is paid at once).

    ## Starting State

    Hand palm-up at its home pose, palm horizontal; the object at rest on the episode's initial
    face (the face pair is chosen per reset, see Goals below)
    with its centre of mass above ``drop_spot``, shifted by up to 2 mm along the palm and
    turned by up to 0.02 rad about the palm normal (seeded; ``randomize`` widens both). The
    default spot depends on the direction the roll's plan chose (``env.unwrapped.roll_plan``,
    below): rolling forward, x = 0 and the z that puts the object's wrist-side edge 2.5 mm
    inside the palm's wrist edge (``PalmRollEnv.default_drop_spot``; hand z = -0.027 m for the
    4 cm cube), so that the whole palm and the straight fingers lie ahead of it to roll on: a
    three-face roll of the cube covers 12 cm, more than the 9.9 cm palm; rolling backward,
    the z that puts its fingertip-side edge 2.5 mm inside the end of the straight fingers
    (hand z = 0.1375 m).

    ## The roll's plan

    The constructor plans the roll with :func:`palm_roll_env.roll_plan.roll_plan` from
    ``initial_face`` to ``target_face`` (from ``drop_spot`` when given, in ``roll_direction``
    when given) and keeps it as
    ``env.unwrapped.roll_plan``: the direction (forward toward the fingertips when that fits,
    else backward toward the wrist), the contact cycles with the faces passed over, the
    distance. A pair the plan rules out raises
    :class:`~palm_roll_env.roll_plan.UnreachableRollError` (a ``ValueError``) naming the
    reason: a start or target face the prism cannot rest on, a roll longer than the palm and
    straight fingers, a tip-over that needs a tilt beyond ``atan(friction)`` or the 60 deg tilt
    range (``require_reachable=False`` keeps the plan and runs such an episode anyway). The
    plan is made for the unrandomised object.

    ## Goals

    Each reset chooses the episode's (initial face, target face) pair, as goal-conditioned envs
    draw their goals; ``env.unwrapped.initial_face`` / ``target_face`` are the episode's pair:

    - ``reset(options={"initial_face": i, "target_face": k})`` (either key alone keeps the
      constructor's other face) for one episode;
    - ``reset(options={"random_faces": True})``, or ``random_faces=True`` at construction for
      every reset: a pair of two different faces the prism can rest on, drawn uniformly from
      the env's generator (reproducible from the reset seed);
    - otherwise the constructor's pair.

    Every pair passes the same checks as the constructor's (``RollEnv._check_face_pair``);
    another key of ``options``, or a face pair together with ``random_faces``, raises
    ValueError.

    ## Episode End

    Termination:

    1. success -- the object is at rest (centre-of-mass speed < 0.01 m/s and angular speed <
       0.2 rad/s for 0.2 s) on ``target_face``, resting on the hand: supported from below by
       the palm or the straight fingers only (no hand contact more than 5 mm above the palm
       plane, so an object held by the fingers does not count), and not touching the table
       (``info["is_success"]``);
    2. failure -- the object is lost: it touches the table or the floor, or its centre of
       mass is more than 0.15 m from the palm centre (``info["dropped"]``);
    3. failure -- the simulation diverged (``info["sim_unstable"]``); the last healthy
       observation is returned, never NaN.

    Truncation: 500 steps (5 s at the default ``frame_skip`` of 10) by ``max_episode_steps``;
    in ``"cycle"`` mode by the env itself at ``cycle_step_limit`` env steps (see Action Space).

    ## Information

    True state for evaluation: ``object_pos``, ``object_quat`` (w, x, y, z; MuJoCo's body
    quaternion, continuous along the episode), ``object_velocity`` (of the centre of mass:
    linear, angular; world), ``resting_face``, ``kinetic_energy`` (J, eq. 5), ``palm_tilt``
    (rad), ``contact_count`` (object-hand contacts), ``on_hand`` (resting on the hand as in
    success 1), ``at_rest``, ``dropped``, ``sim_unstable``, ``is_success``, ``time`` (s),
    ``perturbation_force`` (N, world; zeros without ``perturbation``), and the reward terms
    (with ``reward_type="dense"`` also ``reward_shaping`` and ``previous_achieved_goal``). In
    ``"cycle"`` mode the info is that of the cycle's last env step plus ``cycle_end`` (why it
    ended: ``CycleEnd`` values "apex", "apex_backward", "rest", "terminated", "cap",
    "time_limit"), ``cycle_face``, ``cycle_tilt`` (rad), ``cycle_env_steps``,
    ``cycle_physics_steps`` (= env steps x ``frame_skip``) and ``episode_env_steps``.
    Every array of the observation and the info is the caller's own, new at every step.

    ## Arguments

    | Parameter          | Type                     | Default  | Description |
    |--------------------|--------------------------|----------|-------------|
    | `prism`            | str or PrismSpec         | "cube"   | catalogue name (`palm_roll_env.catalogue`), family name `family:<seed>:<index>` (`palm_roll_env.prism_family`) or a spec |
    | `initial_face`     | int                      | 0        | face the object starts on (one it can rest on) |
    | `target_face`      | int                      | 2        | face it must come to rest on (the pair must be reachable, see The roll's plan) |
    | `mass`             | float or None            | None     | object mass (kg); None keeps the prism's |
    | `friction`         | float or None            | None     | object friction coefficient; None keeps the prism's (1.5) |
    | `com_offset`       | 3 floats or None         | None     | centre-of-mass offset (m); None keeps the prism's |
    | `vision_noise_std` | float                    | 0.0      | std of the vision noise per coordinate (m) |
    | `vision_vertices`  | int                      | 3        | corners the vision sensor tracks (>= 3) |
    | `frame_skip`       | int                      | 10       | physics steps (1 ms) per env step |
    | `randomize`        | dict, Randomization or None | None  | per-reset ranges: mass, friction, com_offset, vision_noise_std, drop_position, drop_angle |
    | `drop_spot`        | (float, float) or None   | None     | hand (x, z) of the start spot (m), x within 0.1 m, z from -0.1 m to the fingers' end, 0.1375 m; None: at the palm's wrist edge, or the fingers' end for a backward roll (see Starting State) |
    | `action_mode`      | "tilt", "full" or "cycle" | "tilt"  | see Action Space |
    | `max_tilt_rate`    | float                    | 3.0      | rate limit of the tilt target, both modes (rad/s) |
    | `tilt_axis`        | float                    | 0.0      | tilt mode: hand z (m) of the line along hand x the palm turns about (the mount slides keep it still); 0 is the mount's hinge through the palm centre |
    | `rough_faces`      | float                    | 0.0      | bump height of rough faces (m, Fig. 8b); the prior stays smooth |
    | `end_tilt`         | float                    | 0.0      | tilt of one end face (rad, Fig. 8a); the prior stays a prism |
    | `prior_mass`       | float or None            | None     | mass the prior claims (kg), to model a wrong mass |
    | `render_mode`      | str or None              | None     | "rgb_array" (uint8 (h, w, 3)), "depth_array" (float32 (h, w), metres along the view axis), "rgbd_tuple" (both), or "human" (MuJoCo's viewer; only with a display); see Rendering |
    | `width`, `height`  | int                      | 640, 480 | rendered image size (px) |
    | `camera`           | str or None              | None     | another name of `camera_name` (kept from earlier versions) |
    | `perturbation`     | Perturbation, dict or None | None   | random force pulses on the object (`palm_roll_env.perturbation`); `info["perturbation_force"]` is the force (N, world) applied during the step |
    | `require_reachable` | bool                    | True     | raise `UnreachableRollError` for a face pair the roll's plan rules out; False keeps the plan (`roll_plan.reason`) and runs the episode anyway, e.g. to study sliding |
    | `roll_direction`   | "forward", "backward" or None | None | the rolling direction; None lets the roll's plan choose (forward when it fits, else backward) |
    | `camera_name`      | str or None              | None     | scene camera of `render()`: "side" (fixed, along hand x at palm height), "overview" (fixed, 3/4 view of hand and table) or "follow" (rides with the hand); None: "side" here, "follow" on GraspRoll-v0 |
    | `camera_id`        | int or None              | None     | the camera by index instead (0 overview, 1 side, 2 follow; -1 MuJoCo's free camera); at most one of `camera_name` and `camera_id` |

    ## Rendering

    As in Gymnasium's MuJoCo environments: ``env.unwrapped.model`` and ``env.unwrapped.data``
    are the ``MjModel`` and ``MjData`` being stepped; ``metadata["render_modes"]`` lists the
    modes above ("human" only when a display is set); ``render()`` without a render mode warns
    and returns None. A bad camera raises ValueError naming the valid ones. Without a display,
    frames are drawn through EGL (``MUJOCO_GL`` unset or ``egl``) whatever was imported first;
    ``MUJOCO_GL=osmesa`` or ``glfw`` choose another backend.
    | `reward_type`      | str                      | "default" | "default", "sparse" or "dense" (see Rewards) |
    | `reward_gamma`     | float                    | 0.99     | the discount of the dense reward's shaping, in [0, 1] |
    | `random_faces`     | bool                     | False    | draw the face pair at every reset (see Goals) |
    | `cycle_max_steps`  | int                      | 300      | cycle mode: the env steps after which a cycle ends anyway |
    | `cycle_step_limit` | int                      | 500      | cycle mode: the env steps after which the episode is truncated |

    ## Version History

    - v0: initial version.
    """

    off_hand_distance: ClassVar[float] = 0.15
    action_modes: ClassVar[tuple[str, ...]] = ("full", "tilt", "cycle")

    def _reset_task(self, variation: Variation) -> None:
        rng = self.np_random
        if self.randomization.drop_position is None:
            shift = tuple(rng.uniform(-DROP_JITTER, DROP_JITTER, size=2))
        else:
            shift = variation.drop_shift
        if self.randomization.drop_angle is None:
            yaw = float(rng.uniform(-ANGLE_JITTER, ANGLE_JITTER))
        else:
            yaw = variation.drop_angle
        direction = RollDirection.FORWARD if self.roll_plan is None else self.roll_plan.direction
        spot = self.drop_spot or self.default_drop_spot(self._prism, self.initial_face, direction)
        spot = (spot[0] + float(shift[0]), spot[1] + float(shift[1]))
        self.sim.place_on_palm(self.initial_face, spot=spot, yaw=yaw)

    @staticmethod
    def default_drop_spot(
        prism: PrismSpec, face: int, direction: RollDirection = RollDirection.FORWARD
    ) -> tuple[float, float]:
        """The start spot used when ``drop_spot`` is None: hand (x, z) of the centre of mass.

        :func:`palm_roll_env.roll_plan.default_start_spot`: x = 0 and, rolling forward, z such
        that the object resting on ``face`` ends ``START_EDGE_GAP`` short of the palm's wrist
        edge, which leaves the whole rest of the palm (and the straight fingers) to roll toward
        the fingertips; rolling backward, as far short of the straight fingers' end.
        """
        return default_start_spot(prism, face, direction)

    def _task_failure(self) -> bool:
        on_table, on_floor = self.sim.object_touches_world()
        far = self.sim.com_distance() > self.off_hand_distance
        return on_table or on_floor or far

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
