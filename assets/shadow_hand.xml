<!--
  Right Shadow Dexterous Hand (24 joints) on a 6-DOF arm mount, written for palm-roll-env.

  Built from the hand's published kinematics and masses (link lengths, joint axes and ranges,
  link masses); collision shapes are primitives. See README.md beside this file.

  Hand frame = site "palm_center" on body "palm" (the palm body's own frame): origin at the
  centre of the palm's flat front surface, x across the palm toward the thumb, y the palm
  normal (out of the palm), z toward the fingertips.

  With every joint at zero the hand is palm-up: hand x = world +y, hand y = world +z,
  hand z = world +x, palm_center at world (0, 0, 0.60).
-->
<mujoco model="shadow_hand_right">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="shadow">
      <!-- Every hand and mount joint is a servoed degree of freedom. -->
      <default class="finger">
        <joint type="hinge" damping="0.15" armature="0.001" frictionloss="0"/>
      </default>
      <default class="thumb">
        <joint type="hinge" damping="0.2" armature="0.001"/>
      </default>
      <default class="wrist">
        <joint type="hinge" damping="6" armature="0.01"/>
      </default>
      <default class="mount_slide">
        <joint type="slide" damping="400" armature="0"/>
      </default>
      <default class="mount_hinge">
        <joint type="hinge" damping="20" armature="0.02"/>
      </default>
      <!-- Collision geoms of the hand (primitives: a box palm, capsule phalanges). Group 3:
           pictures, which draw groups 0-2, do not show them; the visual shell below covers
           them. -->
      <default class="hand_collision">
        <geom group="3" contype="1" conaffinity="1" condim="3" friction="1.5 0.005 0.0001"
              density="0" material="palm"/>
      </default>
      <!-- Visual-only geoms (group 1): the Shadow Hand's look. No contact (contype and
           conaffinity 0) and no mass (density 0; every body's inertia is explicit anyway). -->
      <default class="hand_visual">
        <geom group="1" contype="0" conaffinity="0" density="0" material="palm"/>
        <!-- Joint housings: cylinders across a finger, along its hinge axis (hand x). -->
        <default class="joint_visual">
          <geom type="cylinder" zaxis="1 0 0" material="knuckle"/>
        </default>
        <!-- Phalanx covers: boxes a little inside the collision capsule's radius across and
             along the palm normal, so the finger reads square-edged but nothing pokes out
             where the object can touch. -->
        <default class="phalanx_visual">
          <geom type="box" material="phalanx"/>
        </default>
        <default class="tip_visual">
          <geom type="ellipsoid" material="fingertip"/>
        </default>
      </default>
      <default class="knuckle_visual">
        <geom type="sphere" size="0.0085" group="1" contype="0" conaffinity="0" density="0"
              material="knuckle"/>
      </default>
      <default class="tip">
        <site type="sphere" size="0.003" group="4" rgba="1 0.2 0.2 1"/>
      </default>
    </default>
  </default>

  <asset>
    <!-- The Shadow Hand's colours: black covers, brushed-aluminium joints and wrist, dark
         grey fingertips, a black forearm housing on an aluminium base. -->
    <material name="palm" rgba="0.1 0.1 0.11 1" specular="0.35" shininess="0.5"/>
    <material name="palm_face" rgba="0.16 0.16 0.17 1" specular="0.2" shininess="0.3"/>
    <material name="phalanx" rgba="0.09 0.09 0.1 1" specular="0.35" shininess="0.5"/>
    <material name="fingertip" rgba="0.3 0.3 0.32 1" specular="0.2" shininess="0.3"/>
    <material name="knuckle" rgba="0.72 0.73 0.75 1" specular="0.6" shininess="0.7"/>
    <material name="forearm" rgba="0.12 0.12 0.13 1" specular="0.4" shininess="0.5"/>
    <material name="mount" rgba="0.62 0.63 0.66 1" specular="0.5" shininess="0.6"/>
  </asset>

  <worldbody>
    <!-- Arm mount: slides along world x, y, z, yaw about world z, roll about the forearm
         axis (world x at home) and tilt about the hand x axis; the hinge axes pass through
         the palm centre (0, 0, 0.60). An arm would carry the weight: gravcomp="1". -->
    <body name="mount_base" pos="0 0 0.60" childclass="shadow">
      <body name="mount_x_link" gravcomp="1">
        <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
        <joint name="mount_x" class="mount_slide" axis="1 0 0" range="-0.35 0.35"/>
        <body name="mount_y_link" gravcomp="1">
          <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
          <joint name="mount_y" class="mount_slide" axis="0 1 0" range="-0.35 0.35"/>
          <body name="mount_z_link" gravcomp="1">
            <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
            <joint name="mount_z" class="mount_slide" axis="0 0 1" range="-0.35 0.35"/>
            <body name="mount_yaw_link" gravcomp="1">
              <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
              <joint name="mount_yaw" class="mount_hinge" axis="0 0 1" range="-3.141593 3.141593"/>
              <!-- "follow": a camera that follows the hand. It rides on the mount after the yaw and
                   before the roll and tilt, with its origin at the palm centre: it keeps the hand
                   framed while the mount moves and yaws, and does not turn with the hand's roll
                   (palm-down to palm-up) or tilt. It looks along +y of this frame from 0.32 m,
                   slightly above the palm: at the little-finger side of the palm-up hand (the
                   rolling plane, fingertips to the right, as the side camera shows it), at the
                   thumb side of the palm-down hand (the grasp), and into the palm halfway
                   through the turn. -->
              <camera name="follow" pos="0.03 -0.32 0.05" xyaxes="1 0 0 0 0.1393 0.9903" fovy="40"/>
              <body name="mount_roll_link" gravcomp="1">
                <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
                <!-- Roll about the forearm axis: pi turns the palm-up hand palm-down. -->
                <joint name="mount_roll" class="mount_hinge" axis="1 0 0" range="-0.6 3.8"/>
                <!-- From here on the frames are hand frames: x = world y, y = world z,
                     z = world x at home. -->
                <body name="forearm" xyaxes="0 1 0 0 0 1" gravcomp="1">
                  <!-- Tilt about the hand x axis; positive sends the fingertips (+z) down. -->
                  <joint name="mount_tilt" class="mount_hinge" axis="1 0 0" range="-1.5708 1.5708"/>
                  <inertial pos="0 -0.015 -0.235" mass="1.0" diaginertia="5.4e-3 5.4e-3 4.5e-4"/>
                  <!-- Forearm: visual only, so that it never touches the table or the object. The
                       Shadow Hand's motor housing: a black box of rounded section (two boxes and
                       four edge capsules), an aluminium plate where the wrist leaves it, and the
                       aluminium base it is mounted on. -->
                  <geom class="hand_visual" name="forearm_visual" type="box" size="0.036 0.018 0.1"
                        pos="0 -0.015 -0.25" material="forearm"/>
                  <geom class="hand_visual" name="forearm_core" type="box" size="0.026 0.028 0.1"
                        pos="0 -0.015 -0.25" material="forearm"/>
                  <geom class="hand_visual" name="forearm_edge_1" type="capsule" size="0.01"
                        fromto="0.026 -0.005 -0.15 0.026 -0.005 -0.35" material="forearm"/>
                  <geom class="hand_visual" name="forearm_edge_2" type="capsule" size="0.01"
                        fromto="-0.026 -0.005 -0.15 -0.026 -0.005 -0.35" material="forearm"/>
                  <geom class="hand_visual" name="forearm_edge_3" type="capsule" size="0.01"
                        fromto="0.026 -0.025 -0.15 0.026 -0.025 -0.35" material="forearm"/>
                  <geom class="hand_visual" name="forearm_edge_4" type="capsule" size="0.01"
                        fromto="-0.026 -0.025 -0.15 -0.026 -0.025 -0.35" material="forearm"/>
                  <geom class="hand_visual" name="forearm_plate" type="box" size="0.03 0.022 0.004"
                        pos="0 -0.015 -0.148" material="mount"/>
                  <geom class="hand_visual" name="forearm_cuff" type="cylinder" size="0.042 0.012"
                        pos="0 -0.015 -0.35" material="mount"/>
                  <body name="wrist" pos="0 -0.011 -0.089" gravcomp="1">
                    <inertial pos="0 0 0" mass="0.1" diaginertia="1.125e-05 1.9e-05 1.9e-05"/>
                    <!-- WRJ2: radial (+, toward the thumb, +x) / ulnar deviation about hand y. -->
                    <joint name="WRJ2" class="wrist" axis="0 1 0" range="-0.523599 0.174533"/>
                    <geom class="hand_collision" name="wrist_collision" type="capsule" size="0.013"
                          fromto="-0.02 0 0 0.02 0 0" material="knuckle"/>
                    <geom class="hand_visual" name="wrist_neck" type="capsule" size="0.02"
                          fromto="0 -0.004 -0.005 0 -0.004 -0.055" material="mount"/>
                    <geom class="joint_visual" name="wrist_joint" size="0.015 0.024"/>
                    <body name="palm" pos="0 0.011 0.089" gravcomp="1">
                      <inertial pos="0 -0.011 0" mass="0.3" diaginertia="2.571e-04 4.214e-04 1.885e-04"/>
                      <!-- WRJ1: positive flexes the palm toward its normal (+y). -->
                      <joint name="WRJ1" class="wrist" pos="0 -0.011 -0.055" axis="-1 0 0" range="-0.698132 0.488692"/>
                      <geom class="hand_collision" name="palm_collision" type="box"
                            size="0.042 0.011 0.0495" pos="0 -0.011 0"/>
                      <!-- The palm's visual shell: the flat front is the collision box's face
                           (y = 0) with rounded corners; the back is domed; the thenar pad
                           rises under the thumb base; nothing rises above y = 0. -->
                      <geom class="hand_visual" name="palm_front" type="box" size="0.032 0.0105 0.0495"
                            pos="0 -0.0112 0" material="palm_face"/>
                      <geom class="hand_visual" name="palm_sides" type="box" size="0.042 0.0104 0.0395"
                            pos="0 -0.0114 0" material="palm_face"/>
                      <geom class="hand_visual" name="palm_corner_ff" type="cylinder" size="0.01 0.0105"
                            pos="0.032 -0.0112 0.0395" zaxis="0 1 0" material="palm_face"/>
                      <geom class="hand_visual" name="palm_corner_lf" type="cylinder" size="0.01 0.0105"
                            pos="-0.032 -0.0112 0.0395" zaxis="0 1 0" material="palm_face"/>
                      <geom class="hand_visual" name="palm_corner_th" type="cylinder" size="0.01 0.0105"
                            pos="0.032 -0.0112 -0.0395" zaxis="0 1 0" material="palm_face"/>
                      <geom class="hand_visual" name="palm_corner_wr" type="cylinder" size="0.01 0.0105"
                            pos="-0.032 -0.0112 -0.0395" zaxis="0 1 0" material="palm_face"/>
                      <geom class="hand_visual" name="palm_back" type="ellipsoid" size="0.041 0.011 0.05"
                            pos="0 -0.021 -0.002"/>
                      <geom class="hand_visual" name="palm_thenar" type="ellipsoid" size="0.014 0.008 0.026"
                            pos="0.027 -0.0125 -0.02" euler="0 0.5 0"/>
                      <geom class="hand_visual" name="palm_heel" type="capsule" size="0.012"
                            fromto="-0.028 -0.013 -0.046 0.02 -0.013 -0.046"/>
                      <site name="palm_center" pos="0 0 0" size="0.004" group="4" rgba="0.1 0.9 0.1 1"/>
                  <!-- First finger (index), thumb side. -->
                  <body name="ffknuckle" pos="0.033 -0.011 0.0495" gravcomp="1">
                    <inertial pos="0 0 0" mass="0.008" diaginertia="3.200e-07 3.200e-07 3.200e-07"/>
                    <joint name="FFJ4" class="finger" axis="0 -1 0" range="-0.349066 0.349066"/>
                    <geom class="knuckle_visual" name="ffknuckle_visual"/>
                    <body name="ffproximal" gravcomp="1">
                      <inertial pos="0 0 0.0225" mass="0.03" diaginertia="5.812e-06 5.812e-06 1.500e-06"/>
                      <joint name="FFJ3" class="finger" axis="-1 0 0" range="-0.261799 1.570796"/>
                      <geom class="hand_collision" name="ffproximal_collision" type="capsule" size="0.01" fromto="0 0 0 0 0 0.045" material="phalanx"/>
                      <geom class="phalanx_visual" name="ffproximal_visual" size="0.0088 0.0088 0.0165" pos="0 0 0.0225"/>
                      <geom class="joint_visual" name="ffj3_visual" size="0.0095 0.0092"/>
                      <body name="ffmiddle" pos="0 0 0.045" gravcomp="1">
                        <inertial pos="0 0 0.0125" mass="0.017" diaginertia="1.230e-06 1.230e-06 6.885e-07"/>
                        <joint name="FFJ2" class="finger" axis="-1 0 0" range="0.000000 1.570796"/>
                        <geom class="hand_collision" name="ffmiddle_collision" type="capsule" size="0.009" fromto="0 0 0 0 0 0.025" material="phalanx"/>
                        <geom class="phalanx_visual" name="ffmiddle_visual" size="0.0079 0.0079 0.0075" pos="0 0 0.0125"/>
                        <geom class="joint_visual" name="ffj2_visual" size="0.0088 0.0086"/>
                        <body name="ffdistal" pos="0 0 0.025" gravcomp="1">
                          <inertial pos="0 0 0.013" mass="0.012" diaginertia="8.680e-07 8.680e-07 3.840e-07"/>
                          <joint name="FFJ1" class="finger" axis="-1 0 0" range="0.000000 1.570796"/>
                          <geom class="hand_collision" name="ffdistal_collision" type="capsule" size="0.008" fromto="0 0 0 0 0 0.018" material="fingertip"/>
                          <geom class="joint_visual" name="ffj1_visual" size="0.008 0.0079"/>
                          <geom class="tip_visual" name="fftip_visual" size="0.0079 0.0079 0.0125" pos="0 0 0.0135"/>
                          <site name="ff_tip" class="tip" pos="0 0 0.026"/>
                        </body>
                      </body>
                    </body>
                  </body>
                  <!-- Middle finger. -->
                  <body name="mfknuckle" pos="0.011 -0.011 0.0495" gravcomp="1">
                    <inertial pos="0 0 0" mass="0.008" diaginertia="3.200e-07 3.200e-07 3.200e-07"/>
                    <joint name="MFJ4" class="finger" axis="0 -1 0" range="-0.349066 0.349066"/>
                    <geom class="knuckle_visual" name="mfknuckle_visual"/>
                    <body name="mfproximal" gravcomp="1">
                      <inertial pos="0 0 0.0225" mass="0.03" diaginertia="5.812e-06 5.812e-06 1.500e-06"/>
                      <joint name="MFJ3" class="finger" axis="-1 0 0" range="-0.261799 1.570796"/>
                      <geom class="hand_collision" name="mfproximal_collision" type="capsule" size="0.01" fromto="0 0 0 0 0 0.045" material="phalanx"/>
                      <geom class="phalanx_visual" name="mfproximal_visual" size="0.0088 0.0088 0.0165" pos="0 0 0.0225"/>
                      <geom class="joint_visual" name="mfj3_visual" size="0.0095 0.0092"/>
                      <body name="mfmiddle" pos="0 0 0.045" gravcomp="1">
                        <inertial pos="0 0 0.0125" mass="0.017" diaginertia="1.230e-06 1.230e-06 6.885e-07"/>
                        <joint name="MFJ2" class="finger" axis="-1 0 0" range="0.000000 1.570796"/>
                        <geom class="hand_collision" name="mfmiddle_collision" type="capsule" size="0.009" fromto="0 0 0 0 0 0.025" material="phalanx"/>
                        <geom class="phalanx_visual" name="mfmiddle_visual" size="0.0079 0.0079 0.0075" pos="0 0 0.0125"/>
                        <geom class="joint_visual" name="mfj2_visual" size="0.0088 0.0086"/>
                        <body name="mfdistal" pos="0 0 0.025" gravcomp="1">
                          <inertial pos="0 0 0.013" mass="0.012" diaginertia="8.680e-07 8.680e-07 3.840e-07"/>
                          <joint name="MFJ1" class="finger" axis="-1 0 0" range="0.000000 1.570796"/>
                          <geom class="hand_collision" name="mfdistal_collision" type="capsule" size="0.008" fromto="0 0 0 0 0 0.018" material="fingertip"/>
                          <geom class="joint_visual" name="mfj1_visual" size="0.008 0.0079"/>
                          <geom class="tip_visual" name="mftip_visual" size="0.0079 0.0079 0.0125" pos="0 0 0.0135"/>
                          <site name="mf_tip" class="tip" pos="0 0 0.026"/>
                        </body>
                      </body>
                    </body>
                  </body>
                  <!-- Ring finger. -->
                  <body name="rfknuckle" pos="-0.011 -0.011 0.0495" gravcomp="1">
                    <inertial pos="0 0 0" mass="0.008" diaginertia="3.200e-07 3.200e-07 3.200e-07"/>
                    <joint name="RFJ4" class="finger" axis="0 1 0" range="-0.349066 0.349066"/>
                    <geom class="knuckle_visual" name="rfknuckle_visual"/>
                    <body name="rfproximal" gravcomp="1">
                      <inertial pos="0 0 0.0225" mass="0.03" diaginertia="5.812e-06 5.812e-06 1.500e-06"/>
                      <joint name="RFJ3" class="finger" axis="-1 0 0" range="-0.261799 1.570796"/>
                      <geom class="hand_collision" name="rfproximal_collision" type="capsule" size="0.01" fromto="0 0 0 0 0 0.045" material="phalanx"/>
                      <geom class="phalanx_visual" name="rfproximal_visual" size="0.0088 0.0088 0.0165" pos="0 0 0.0225"/>
                      <geom class="joint_visual" name="rfj3_visual" size="0.0095 0.0092"/>
                      <body name="rfmiddle" pos="0 0 0.045" gravcomp="1">
                        <inertial pos="0 0 0.0125" mass="0.017" diaginertia="1.230e-06 1.230e-06 6.885e-07"/>
                        <joint name="RFJ2" class="finger" axis="-1 0 0" range="0.000000 1.570796"/>
                        <geom class="hand_collision" name="rfmiddle_collision" type="capsule" size="0.009" fromto="0 0 0 0 0 0.025" material="phalanx"/>
                        <geom class="phalanx_visual" name="rfmiddle_visual" size="0.0079 0.0079 0.0075" pos="0 0 0.0125"/>
                        <geom class="joint_visual" name="rfj2_visual" size="0.0088 0.0086"/>
                        <body name="rfdistal" pos="0 0 0.025" gravcomp="1">
                          <inertial pos="0 0 0.013" mass="0.012" diaginertia="8.680e-07 8.680e-07 3.840e-07"/>
                          <joint name="RFJ1" class="finger" axis="-1 0 0" range="0.000000 1.570796"/>
                          <geom class="hand_collision" name="rfdistal_collision" type="capsule" size="0.008" fromto="0 0 0 0 0 0.018" material="fingertip"/>
                          <geom class="joint_visual" name="rfj1_visual" size="0.008 0.0079"/>
                          <geom class="tip_visual" name="rftip_visual" size="0.0079 0.0079 0.0125" pos="0 0 0.0135"/>
                          <site name="rf_tip" class="tip" pos="0 0 0.026"/>
                        </body>
                      </body>
                    </body>
                  </body>
                  <!-- Little finger: an extra metacarpal link inside the palm (LFJ5). -->
                  <body name="lfmetacarpal" pos="-0.0165 -0.011 0.0055" gravcomp="1">
                    <inertial pos="-0.008 0 0.022" mass="0.008" diaginertia="1.560e-06 1.560e-06 5.330e-07"/>
                    <joint name="LFJ5" class="finger" axis="-0.573576 0 -0.819152" range="0.000000 0.785398"/>
                    <body name="lfknuckle" pos="-0.0165 0 0.044" gravcomp="1">
                      <inertial pos="0 0 0" mass="0.008" diaginertia="3.200e-07 3.200e-07 3.200e-07"/>
                      <joint name="LFJ4" class="finger" axis="0 1 0" range="-0.349066 0.349066"/>
                      <geom class="knuckle_visual" name="lfknuckle_visual"/>
                      <body name="lfproximal" gravcomp="1">
                        <inertial pos="0 0 0.0225" mass="0.03" diaginertia="5.812e-06 5.812e-06 1.500e-06"/>
                        <joint name="LFJ3" class="finger" axis="-1 0 0" range="-0.261799 1.570796"/>
                        <geom class="hand_collision" name="lfproximal_collision" type="capsule" size="0.01" fromto="0 0 0 0 0 0.045" material="phalanx"/>
                      <geom class="phalanx_visual" name="lfproximal_visual" size="0.0088 0.0088 0.0165" pos="0 0 0.0225"/>
                      <geom class="joint_visual" name="lfj3_visual" size="0.0095 0.0092"/>
                        <body name="lfmiddle" pos="0 0 0.045" gravcomp="1">
                          <inertial pos="0 0 0.0125" mass="0.017" diaginertia="1.230e-06 1.230e-06 6.885e-07"/>
                          <joint name="LFJ2" class="finger" axis="-1 0 0" range="0.000000 1.570796"/>
                          <geom class="hand_collision" name="lfmiddle_collision" type="capsule" size="0.009" fromto="0 0 0 0 0 0.025" material="phalanx"/>
                        <geom class="phalanx_visual" name="lfmiddle_visual" size="0.0079 0.0079 0.0075" pos="0 0 0.0125"/>
                        <geom class="joint_visual" name="lfj2_visual" size="0.0088 0.0086"/>
                          <body name="lfdistal" pos="0 0 0.025" gravcomp="1">
                            <inertial pos="0 0 0.013" mass="0.012" diaginertia="8.680e-07 8.680e-07 3.840e-07"/>
                            <joint name="LFJ1" class="finger" axis="-1 0 0" range="0.000000 1.570796"/>
                            <geom class="hand_collision" name="lfdistal_collision" type="capsule" size="0.008" fromto="0 0 0 0 0 0.018" material="fingertip"/>
                          <geom class="joint_visual" name="lfj1_visual" size="0.008 0.0079"/>
                          <geom class="tip_visual" name="lftip_visual" size="0.0079 0.0079 0.0125" pos="0 0 0.0135"/>
                            <site name="lf_tip" class="tip" pos="0 0 0.026"/>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                  <!-- Thumb. thbase frame: z along the thumb's rest direction, 45 deg from the fingers
                       toward the thumb side (+x), lying in the palm plane. -->
                  <body name="thbase" pos="0.034 -0.011 -0.015" axisangle="0 1 0 0.785398" gravcomp="1">
                    <inertial pos="0 0 0" mass="0.008" diaginertia="3.200e-07 3.200e-07 3.200e-07"/>
                    <!-- THJ5: rotation about the thumb's rest axis; positive swings the raised thumb across
                         the palm (opposition). -->
                    <joint name="THJ5" class="thumb" axis="0 0 1" range="-1.047198 1.047198"/>
                    <geom class="hand_visual" name="thbase_visual" type="cylinder" size="0.0105 0.009"
                          pos="0 0 -0.002" material="knuckle"/>
                    <body name="thproximal" gravcomp="1">
                      <inertial pos="0 0 0.019" mass="0.03" diaginertia="4.517e-06 4.517e-06 1.815e-06"/>
                      <!-- THJ4: positive lifts the thumb out of the palm plane toward the palm side (+y). -->
                      <joint name="THJ4" class="thumb" axis="-1 0 0" range="0.000000 1.221730"/>
                      <geom class="hand_collision" name="thproximal_collision" type="capsule" size="0.011" fromto="0 0 0 0 0 0.038" material="phalanx"/>
                      <geom class="phalanx_visual" name="thproximal_visual" size="0.0097 0.0097 0.013" pos="0 0 0.021"/>
                      <geom class="joint_visual" name="thj4_visual" size="0.0115 0.0105"/>
                      <body name="thhub" pos="0 0 0.038" gravcomp="1">
                        <inertial pos="0 0 0" mass="0.008" diaginertia="3.200e-07 3.200e-07 3.200e-07"/>
                        <joint name="THJ3" class="thumb" axis="-1 0 0" range="-0.209440 0.209440"/>
                        <geom class="knuckle_visual" name="thhub_visual"/>
                        <body name="thmiddle" gravcomp="1">
                          <inertial pos="0 0 0.016" mass="0.017" diaginertia="1.834e-06 1.834e-06 7.671e-07"/>
                          <!-- THJ2, THJ1: flexion of the thumb's outer joints, positive curls the tip toward
                               the fingers (across the palm when opposed). -->
                          <joint name="THJ2" class="thumb" axis="0 -1 0" range="-0.698132 0.698132"/>
                          <geom class="hand_collision" name="thmiddle_collision" type="capsule" size="0.0095" fromto="0 0 0 0 0 0.032" material="phalanx"/>
                          <geom class="phalanx_visual" name="thmiddle_visual" size="0.0084 0.0084 0.011" pos="0 0 0.017"/>
                          <body name="thdistal" pos="0 0 0.032" gravcomp="1">
                            <inertial pos="0 0 0.0135" mass="0.012" diaginertia="9.720e-07 9.720e-07 4.860e-07"/>
                            <joint name="THJ1" class="thumb" axis="0 -1 0" range="-0.261799 1.570796"/>
                            <geom class="hand_collision" name="thdistal_collision" type="capsule" size="0.009" fromto="0 0 0 0 0 0.018000000000000002" material="fingertip"/>
                            <geom class="joint_visual" name="thj1_visual" size="0.0088 0.0088" zaxis="0 1 0"/>
                            <geom class="tip_visual" name="thtip_visual" size="0.0089 0.0089 0.0135" pos="0 0 0.0135"/>
                            <site name="th_tip" class="tip" pos="0 0 0.027"/>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- Links that overlap the palm at the knuckles / thumb base (parent-child pairs are
         excluded by MuJoCo itself). -->
    <exclude body1="palm" body2="ffproximal"/>
    <exclude body1="palm" body2="mfproximal"/>
    <exclude body1="palm" body2="rfproximal"/>
    <exclude body1="palm" body2="lfproximal"/>
    <exclude body1="palm" body2="thproximal"/>
    <exclude body1="palm" body2="thmiddle"/>
    <exclude body1="thproximal" body2="thmiddle"/>
    <exclude body1="ffproximal" body2="ffdistal"/>
    <exclude body1="mfproximal" body2="mfdistal"/>
    <exclude body1="rfproximal" body2="rfdistal"/>
    <exclude body1="lfproximal" body2="lfdistal"/>
    <exclude body1="wrist" body2="thproximal"/>
  </contact>

  <equality>
    <!-- J1 follows J2 (stands in for the real hand's underactuated distal coupling). -->
    <joint name="FF_coupling" joint1="FFJ1" joint2="FFJ2" polycoef="0 1 0 0 0"/>
    <joint name="MF_coupling" joint1="MFJ1" joint2="MFJ2" polycoef="0 1 0 0 0"/>
    <joint name="RF_coupling" joint1="RFJ1" joint2="RFJ2" polycoef="0 1 0 0 0"/>
    <joint name="LF_coupling" joint1="LFJ1" joint2="LFJ2" polycoef="0 1 0 0 0"/>
  </equality>

  <actuator>
    <!-- Hand: position servos, one per actuated joint (A_XFJ0 drives XFJ2; XFJ1 follows). -->
    <position name="A_WRJ2" joint="WRJ2" kp="600" ctrlrange="-0.523599 0.174533" forcerange="-10 10"/>
    <position name="A_WRJ1" joint="WRJ1" kp="600" ctrlrange="-0.698132 0.488692" forcerange="-10 10"/>
    <position name="A_FFJ4" joint="FFJ4" kp="5" ctrlrange="-0.349066 0.349066" forcerange="-1.0 1.0"/>
    <position name="A_FFJ3" joint="FFJ3" kp="10" ctrlrange="-0.261799 1.570796" forcerange="-2.0 2.0"/>
    <position name="A_FFJ0" joint="FFJ2" kp="7.5" ctrlrange="0.000000 1.570796" forcerange="-1.5 1.5"/>
    <position name="A_MFJ4" joint="MFJ4" kp="5" ctrlrange="-0.349066 0.349066" forcerange="-1.0 1.0"/>
    <position name="A_MFJ3" joint="MFJ3" kp="10" ctrlrange="-0.261799 1.570796" forcerange="-2.0 2.0"/>
    <position name="A_MFJ0" joint="MFJ2" kp="7.5" ctrlrange="0.000000 1.570796" forcerange="-1.5 1.5"/>
    <position name="A_RFJ4" joint="RFJ4" kp="5" ctrlrange="-0.349066 0.349066" forcerange="-1.0 1.0"/>
    <position name="A_RFJ3" joint="RFJ3" kp="10" ctrlrange="-0.261799 1.570796" forcerange="-2.0 2.0"/>
    <position name="A_RFJ0" joint="RFJ2" kp="7.5" ctrlrange="0.000000 1.570796" forcerange="-1.5 1.5"/>
    <position name="A_LFJ5" joint="LFJ5" kp="5" ctrlrange="0.000000 0.785398" forcerange="-1.5 1.5"/>
    <position name="A_LFJ4" joint="LFJ4" kp="5" ctrlrange="-0.349066 0.349066" forcerange="-1.0 1.0"/>
    <position name="A_LFJ3" joint="LFJ3" kp="10" ctrlrange="-0.261799 1.570796" forcerange="-2.0 2.0"/>
    <position name="A_LFJ0" joint="LFJ2" kp="7.5" ctrlrange="0.000000 1.570796" forcerange="-1.5 1.5"/>
    <position name="A_THJ5" joint="THJ5" kp="10" ctrlrange="-1.047198 1.047198" forcerange="-2.0 2.0"/>
    <position name="A_THJ4" joint="THJ4" kp="10" ctrlrange="0.000000 1.221730" forcerange="-2.0 2.0"/>
    <position name="A_THJ3" joint="THJ3" kp="7.5" ctrlrange="-0.209440 0.209440" forcerange="-1.5 1.5"/>
    <position name="A_THJ2" joint="THJ2" kp="7.5" ctrlrange="-0.698132 0.698132" forcerange="-1.5 1.5"/>
    <position name="A_THJ1" joint="THJ1" kp="7.5" ctrlrange="-0.261799 1.570796" forcerange="-1.5 1.5"/>
    <!-- Arm mount: stiff position servos. -->
    <position name="A_mount_x" joint="mount_x" kp="10000" ctrlrange="-0.35 0.35" forcerange="-200 200"/>
    <position name="A_mount_y" joint="mount_y" kp="10000" ctrlrange="-0.35 0.35" forcerange="-200 200"/>
    <position name="A_mount_z" joint="mount_z" kp="10000" ctrlrange="-0.35 0.35" forcerange="-200 200"/>
    <position name="A_mount_yaw" joint="mount_yaw" kp="1000" ctrlrange="-3.141593 3.141593" forcerange="-80 80"/>
    <position name="A_mount_roll" joint="mount_roll" kp="1000" ctrlrange="-0.6 3.8" forcerange="-80 80"/>
    <position name="A_mount_tilt" joint="mount_tilt" kp="1000" ctrlrange="-1.5708 1.5708" forcerange="-80 80"/>
  </actuator>

  <keyframe>
    <!-- All joints zero: palm-up at (0, 0, 0.60). No qpos given, so the key stays valid when
         bodies (the object) are added to the scene. -->
    <key name="home"/>
  </keyframe>
</mujoco>
