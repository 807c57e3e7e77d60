<!--
  Franka Research 3 with an ATI Gamma wrist force/torque sensor and a Franka Hand.

  Written for handover_sim from the published numbers of docs/robot.md §1
  (link frames, joint and torque limits, inertias; Franka Hand; ATI Gamma). The world
  frame is the robot base frame (z up); collision geometry is primitive capsules.

  Chain: fr3_link0 → … → fr3_link7 → ft_mount (sensor housing, flange side)
         → ft_plate (tool-side plate, carries ft_site) → hand → left/right finger.
  The sensors ft_force/ft_torque measure the wrench the housing exerts on ft_plate's
  subtree (plate + hand + fingers + whatever the fingers hold), in the ft_site frame;
  at rest they read +m·g along the site's up axis. Noise is added in Python (MuJoCo's
  sensor noise attribute is not applied to readings).
-->
<mujoco model="fr3_ft_hand">
  <compiler angle="radian" autolimits="true"/>

  <!-- 1 kHz, the FR3's torque-control rate; implicitfast integrates actuator damping
       implicitly, which keeps the stiff gripper servo stable at this step. Elliptic
       friction cones with impratio 100 make friction nearly as stiff as the normal
       direction, so a grasped object creeps < 0.1 mm in 5 s (impratio 10: 0.8 mm).
       Reviewed for speed (issue 15, bare mj_step on snapshots of real trials, ≈ 46 µs per
       step): every contact a trial makes is one that matters (finger pads, the human's
       pads and palm on the object), the Newton solver converges in 1–3 iterations, and
       the alternatives cost as much or more (sparse Jacobian or condim 4 pads: within
       noise; pyramidal cones 1.7×, CG 2.2×, PGS 6× slower; tolerance 1e-5/1e-6: no gain);
       capping iterations (3) or line search (5) saves ≈ 17 % but diverges within 0.1 s
       from 12 and 5 of 203 trial states. -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="100"/>

  <default>
    <default class="fr3">
      <joint axis="0 0 1"/>
      <!-- Joints 1–4: damping, armature and torque limit as the published FR3 models.
           Joint friction (frictionloss 1.137 / 0.763 / 0.44 / 0.248 N·m) is left out:
           the FR3's torque interface runs on top of its own friction compensation, and
           stiction would break the paper's planning model v̇ = D(u − v) + M⁻¹f. -->
      <default class="shoulder">
        <joint damping="0.21" armature="0.195"/>
        <motor ctrlrange="-87 87"/>
      </default>
      <default class="wrist">
        <joint armature="0.074"/>
        <motor ctrlrange="-12 12"/>
      </default>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0" rgba="0.95 0.95 0.95 1"/>
      </default>
      <!-- Arm links collide with the world (human, floor) but not with each other:
           contype 2 & conaffinity 1 never match another arm geom (2 & 1 = 0). -->
      <default class="collision">
        <geom type="capsule" contype="2" conaffinity="1" group="3" density="0"/>
      </default>
    </default>

    <default class="gripper">
      <default class="gripper_visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0" rgba="0.25 0.25 0.25 1"/>
      </default>
      <default class="gripper_collision">
        <geom type="box" group="3" density="0" condim="3" friction="0.8 0.005 0.0001"/>
      </default>
      <!-- Fingertip pads: rubber, µ = 1.0, torsional and rolling friction (condim 6)
           so a grasped object resists twisting about the closing axis. -->
      <default class="pad">
        <geom type="box" group="3" density="0" condim="6" friction="1.0 0.02 0.0002"
              solref="0.01 1" solimp="0.95 0.99 0.001" rgba="0.1 0.1 0.1 1"/>
      </default>
      <!-- Each finger slides 0–0.04 m (0–0.08 m opening). Armature 0.1 kg stands for
           the motor and gear inertia reflected to the finger (the hand is driven by one
           geared motor); with only the 15 g finger the soft contact lets a 70 N grasp
           sink 5 mm into the object, with it < 2 mm. -->
      <default class="finger">
        <joint type="slide" range="0 0.04" damping="2" armature="0.1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="fr3_link0" childclass="fr3">
      <geom name="fr3_link0_visual" class="visual" type="cylinder" size="0.075 0.07" pos="-0.04 0 0.07"/>
      <geom name="fr3_link0_collision" class="collision" type="cylinder" size="0.075 0.07" pos="-0.04 0 0.07"/>

      <body name="fr3_link1" pos="0 0 0.333">
        <inertial pos="4.128e-07 -0.0181251 -0.0386036" quat="0.998098 -0.0605364 0.00380499 0.0110109"
                  mass="2.92747" diaginertia="0.0239286 0.0227246 0.00610634"/>
        <joint name="fr3_joint1" class="shoulder" range="-2.9007 2.9007"/>
        <geom name="fr3_link1_visual" class="visual" size="0.06" fromto="0 0 -0.19 0 0 -0.03"/>
        <geom name="fr3_link1_collision" class="collision" size="0.06" fromto="0 0 -0.19 0 0 -0.03"/>

        <body name="fr3_link2" quat="1 -1 0 0">
          <inertial pos="0.00318289 -0.0743222 0.00881461" quat="0.502599 0.584437 -0.465998 0.434366"
                    mass="2.93554" diaginertia="0.0629567 0.0411924 0.0246371"/>
          <joint name="fr3_joint2" class="shoulder" range="-1.8361 1.8361"/>
          <geom name="fr3_link2_visual" class="visual" size="0.06" fromto="0 0 0 0 -0.25 0"/>
          <geom name="fr3_link2_collision" class="collision" size="0.06" fromto="0 0 0 0 -0.25 0"/>

          <body name="fr3_link3" pos="0 -0.316 0" quat="1 1 0 0">
            <inertial pos="0.0407016 -0.00482006 -0.0289731" quat="0.921025 -0.244161 0.155272 0.260745"
                      mass="2.2449" diaginertia="0.0267409 0.0189869 0.0171587"/>
            <joint name="fr3_joint3" class="shoulder" range="-2.9007 2.9007"/>
            <geom name="fr3_link3_visual" class="visual" size="0.055" fromto="0 0 -0.12 0 0 -0.04"/>
            <geom name="fr3_link3_collision" class="collision" size="0.055" fromto="0 0 -0.12 0 0 -0.04"/>

            <body name="fr3_link4" pos="0.0825 0 0" quat="1 1 0 0">
              <inertial pos="-0.0459101 0.0630493 -0.00851879" quat="0.438018 0.803311 0.00937812 0.403414"
                        mass="2.6156" diaginertia="0.05139 0.0372717 0.0160047"/>
              <joint name="fr3_joint4" class="shoulder" range="-3.0770 -0.1169"/>
              <geom name="fr3_link4_visual" class="visual" size="0.055" fromto="0 0 0 -0.0825 0.1 0"/>
              <geom name="fr3_link4_collision" class="collision" size="0.055" fromto="0 0 0 -0.0825 0.1 0"/>

              <body name="fr3_link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                <inertial pos="-0.00160396 0.0292536 -0.0972966" quat="0.919031 0.125604 0.0751531 -0.366003"
                          mass="2.32712" diaginertia="0.0579335 0.0449144 0.0130634"/>
                <joint name="fr3_joint5" class="wrist" range="-2.8763 2.8763"/>
                <geom name="fr3_link5_visual" class="visual" size="0.05" fromto="0 0 -0.26 0 0 -0.06"/>
                <geom name="fr3_link5_collision" class="collision" size="0.05" fromto="0 0 -0.26 0 0 -0.06"/>

                <body name="fr3_link6" quat="1 1 0 0">
                  <inertial pos="0.0597131 -0.0410295 -0.0101693" quat="0.621301 0.552665 0.510011 0.220081"
                            mass="1.81704" diaginertia="0.0175039 0.0161123 0.00193529"/>
                  <joint name="fr3_joint6" class="wrist" range="0.4398 4.6216"/>
                  <geom name="fr3_link6_visual" class="visual" size="0.045" fromto="0 0 0 0.088 0 0"/>
                  <geom name="fr3_link6_collision" class="collision" size="0.045" fromto="0.02 0 0 0.088 0 0"/>

                  <body name="fr3_link7" pos="0.088 0 0" quat="1 1 0 0">
                    <inertial pos="0.00452258 0.00862619 -0.0161633" quat="0.727579 0.0978688 -0.24906 0.63168"
                              mass="0.627143" diaginertia="0.000223836 0.000223642 5.64132e-07"/>
                    <joint name="fr3_joint7" class="wrist" range="-3.0508 3.0508"/>
                    <geom name="fr3_link7_visual" class="visual" size="0.04" fromto="0 0 0.0 0 0 0.08"/>
                    <geom name="fr3_link7_collision" class="collision" size="0.04" fromto="0 0 0.03 0 0 0.08"/>
                    <site name="flange" pos="0 0 0.107" size="0.005" group="4"/>

                    <!-- ATI Gamma, 0.25 kg, 33 mm tall: the housing (0.20 kg, flange side)
                         is rigid with link7; the tool-side plate (0.05 kg) is what the
                         sensor weighs, with the hand hanging from it. -->
                    <body name="ft_mount" pos="0 0 0.107">
                      <inertial pos="0 0 0.013" mass="0.20" diaginertia="0.00012 0.00012 0.00014"/>
                      <geom name="ft_housing_visual" class="visual" type="cylinder" size="0.0375 0.013"
                            pos="0 0 0.013" rgba="0.6 0.6 0.65 1"/>
                      <geom name="ft_housing_collision" class="collision" type="cylinder" size="0.0375 0.0165"
                            pos="0 0 0.0165"/>

                      <body name="ft_plate" pos="0 0 0.026">
                        <inertial pos="0 0 0.0035" mass="0.05" diaginertia="0.00002 0.00002 0.000035"/>
                        <geom name="ft_plate_visual" class="visual" type="cylinder" size="0.0375 0.0035"
                              pos="0 0 0.0035" rgba="0.6 0.6 0.65 1"/>
                        <!-- Sensing frame on the tool-side face, z along the flange axis. -->
                        <site name="ft_site" pos="0 0 0" size="0.01" group="4"/>

                        <!-- Franka Hand, −45° about the flange z axis, on top of the 33 mm sensor. -->
                        <body name="hand" pos="0 0 0.007" quat="0.9238795 0 0 -0.3826834" childclass="gripper">
                          <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
                          <geom name="hand_visual" class="gripper_visual" size="0.022 0.1 0.03" pos="0 0 0.03"/>
                          <geom name="hand_collision" class="gripper_collision" size="0.022 0.1 0.03" pos="0 0 0.03"
                                contype="2" conaffinity="1"/>
                          <!-- TCP between the fingertips, 0.1034 m from the hand's base. -->
                          <site name="tcp" pos="0 0 0.1034" size="0.004" rgba="1 0 0 1" group="4"/>

                          <body name="left_finger" pos="0 0 0.0584">
                            <inertial pos="0 0.012 0.025" mass="0.015" diaginertia="2.4e-6 2.4e-6 1e-6"/>
                            <joint name="finger_joint1" class="finger" axis="0 1 0"/>
                            <geom name="left_finger_visual" class="gripper_visual" size="0.0105 0.005 0.0255"
                                  pos="0 0.013 0.0255"/>
                            <geom name="left_finger_collision" class="gripper_collision" size="0.0105 0.005 0.021"
                                  pos="0 0.013 0.021"/>
                            <!-- 17 × 8 × 17 mm pad whose inner face lies at y = 0 when the
                                 finger is closed, centred on the TCP height (0.1034 − 0.0584). -->
                            <geom name="left_pad" class="pad" size="0.0085 0.004 0.0085" pos="0 0.004 0.045"/>
                          </body>
                          <body name="right_finger" pos="0 0 0.0584">
                            <inertial pos="0 -0.012 0.025" mass="0.015" diaginertia="2.4e-6 2.4e-6 1e-6"/>
                            <joint name="finger_joint2" class="finger" axis="0 -1 0"/>
                            <geom name="right_finger_visual" class="gripper_visual" size="0.0105 0.005 0.0255"
                                  pos="0 -0.013 0.0255"/>
                            <geom name="right_finger_collision" class="gripper_collision" size="0.0105 0.005 0.021"
                                  pos="0 -0.013 0.021"/>
                            <geom name="right_pad" class="pad" size="0.0085 0.004 0.0085" pos="0 -0.004 0.045"/>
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
    <exclude name="exclude_hand_link7" body1="hand" body2="fr3_link7"/>
    <exclude name="exclude_hand_ft_mount" body1="hand" body2="ft_mount"/>
    <!-- The robot never touches the world's own geoms (the table it stands on, the floor
         0.75 m below its base): the floor is out of the arm's reach (0.855 m from the
         shoulder at 0.333 m), and the policies' targets are clipped to the workspace box
         (x ≥ 0.5 m, z ≥ 0.27 m), far from the table top (x ≤ 0.2 m, z = 0). Excluding
         these pairs only saves their collision tests (a capsule or box against a plane
         every step, link 1 against the table box): no contact between them was ever
         made, so results are bit-identical (issue 15). -->
    <exclude name="exclude_world_link1" body1="world" body2="fr3_link1"/>
    <exclude name="exclude_world_link2" body1="world" body2="fr3_link2"/>
    <exclude name="exclude_world_link3" body1="world" body2="fr3_link3"/>
    <exclude name="exclude_world_link4" body1="world" body2="fr3_link4"/>
    <exclude name="exclude_world_link5" body1="world" body2="fr3_link5"/>
    <exclude name="exclude_world_link6" body1="world" body2="fr3_link6"/>
    <exclude name="exclude_world_link7" body1="world" body2="fr3_link7"/>
    <exclude name="exclude_world_ft_mount" body1="world" body2="ft_mount"/>
    <exclude name="exclude_world_hand" body1="world" body2="hand"/>
    <exclude name="exclude_world_left_finger" body1="world" body2="left_finger"/>
    <exclude name="exclude_world_right_finger" body1="world" body2="right_finger"/>
  </contact>

  <tendon>
    <!-- Mean finger travel: length = (q1 + q2)/2, the half-opening of the hand. -->
    <fixed name="gripper_split">
      <joint joint="finger_joint1" coef="0.5"/>
      <joint joint="finger_joint2" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <!-- One motor drives both fingers: q2 = q1. -->
    <joint name="finger_coupling" joint1="finger_joint1" joint2="finger_joint2" polycoef="0 1 0 0 0"
           solimp="0.95 0.99 0.001" solref="0.005 1"/>
  </equality>

  <actuator>
    <motor name="fr3_torque1" class="shoulder" joint="fr3_joint1"/>
    <motor name="fr3_torque2" class="shoulder" joint="fr3_joint2"/>
    <motor name="fr3_torque3" class="shoulder" joint="fr3_joint3"/>
    <motor name="fr3_torque4" class="shoulder" joint="fr3_joint4"/>
    <motor name="fr3_torque5" class="wrist" joint="fr3_joint5"/>
    <motor name="fr3_torque6" class="wrist" joint="fr3_joint6"/>
    <motor name="fr3_torque7" class="wrist" joint="fr3_joint7"/>
    <!-- Gripper servo on the mean finger travel (ctrl = target half-opening, m).
         The tendon force splits 0.5/0.5 onto the fingers, so the ±140 N force limit is
         the hand's 70 N continuous grasp force per finger. kp = 140 N / 4 mm = 35000 N/m
         saturates once the target is 4 mm inside the object; kv = 2√(kp·m) = 222 N·s/m
         with the coupled finger mass m = 2·(0.015 + 0.1) kg gives critical damping. -->
    <general name="gripper" tendon="gripper_split" ctrlrange="0 0.04" forcerange="-140 140"
             gainprm="35000" biastype="affine" biasprm="0 -35000 -222"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
  </sensor>

  <keyframe>
    <!-- Franka home posture: gripper pointing down. -->
    <key name="home" qpos="0 0 0 -1.5707963 0 1.5707963 -0.7853982 0.04 0.04"
         ctrl="0 0 0 0 0 0 0 0.04"/>
    <!-- Handover posture: TCP at (0.65, 0, 0.45) m, gripper pointing forward (+x),
         fingers closing along y; found by inverse kinematics with ≥ 0.5 rad joint
         margin; the seed for sampled start poses. -->
    <key name="handover" qpos="0.02 0.135 -0.021 -2.416 -0.001 4.122 -2.353 0.04 0.04"
         ctrl="0 0 0 0 0 0 0 0.04"/>
  </keyframe>
</mujoco>
