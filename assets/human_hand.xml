<!--
  Synthetic human receiver: a hand (palm, thumb pad, index and middle finger pads) on a
  6-DOF impedance "arm" (docs/human.md §1, issue 5).

  Frames. The arm base `base` is fixed at the shoulder; the slide joints x, y, z move the
  hand along the base's (world-aligned) axes and q = 0 puts the hand at its rest pose
  (`arm_x` pos = rest offset from the shoulder). The wrist hinges yaw (z), pitch (y),
  roll (x) rotate about the hand origin, which is the grasp centre between the pads
  (site `grasp`), so a rotation does not move the grasp point.
  Hand frame at zero rotation: the palm faces −x (toward the robot, which stands at
  the world origin), the pads close along y (thumb at −y, index/middle at +y), z up.

  Gains. Every arm actuator is a position actuator, so its kp is a stiffness in the
  joint's unit (N/m for slides, N·m/rad for hinges) and kv a damping (N·s/m,
  N·m·s/rad). The values here are the standalone defaults (K = 400 N/m, critical
  damping kv = 2√(K m) = 2√(400 · 1.0) = 40 N·s/m; rotations 5 N·m/rad with
  I ≈ 2.4e-3 (pitch, roll) … 3.7e-3 (yaw) kg·m² → kv = 2√(5 · 2.4e-3) ≈ 0.22); `add_human_hand` overwrites them
  with the participant's values, derived from the compiled masses.

  Effective mass along each slide = mass of everything it moves:
  x: 0.01 (arm_y) + 0.01 (arm_z) + 2 × 0.01 (yaw, roll bodies) + 0.81 (palm) +
  3 × 0.05 (pads) = 1.01 kg; y: 1.00 kg; z: 0.99 kg. All moving bodies have
  gravcomp = 1, so the hand floats at its target and every vertical force it exerts is
  an impedance force.

  Fingers. Motor actuators: ctrl is the pad's closing force in N (negative opens).
  Joint damping 10 N·s/m sets the free closing speed v = F / 10 (1 N → 0.1 m/s).
  The thumb pushes with F against the two finger pads, which share it (F/2 each).

  Pinch. This file is the whole hand. For a receiver band shorter than 19.5 mm the hand
  is compiled as a fingertip pinch (handover_sim/human/hand_model.py::shape_for_pinch):
  thumb pad narrowed to ±9 mm, the index pad moved level with it (z = 0), the middle
  pad without contacts, undrawn, its motor only opening.

  Contacts. Hand collision geoms have contype 2 / conaffinity 1: they touch the object,
  the robot and the floor (contype 1) but not each other.
-->
<mujoco model="human_hand">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <default class="human">
      <joint damping="0" armature="0"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.87 0.72 0.6 1"/>
      </default>
      <default class="collision">
        <!-- Skin: µ ≈ 0.9 (objects carry priority 1, so their own µ counts against it);
             condim 4 adds torsional friction (soft finger pad, ≈ 0.9 × 5 mm patch). -->
        <geom group="3" contype="2" conaffinity="1" condim="4" friction="0.9 0.0045 0.0001"
              solref="0.01 1" solimp="0.95 0.99 0.001 0.5 2" density="0"/>
      </default>
      <default class="arm_slide">
        <joint type="slide" limited="true"/>
        <position kp="400" kv="40" ctrllimited="true"/>
      </default>
      <default class="arm_hinge">
        <!-- Armature 1e-4 kg·m² (≈ 5 % of the hand's inertia) keeps the wrist well conditioned. -->
        <joint type="hinge" limited="true" range="-1.9 1.9" armature="1e-4"/>
        <position kp="5" kv="0.22" ctrllimited="true" ctrlrange="-1.9 1.9"/>
      </default>
      <default class="pad">
        <!-- Open at q = 0 (inner face 0.085 m from the grasp centre), closed at 0.085. -->
        <joint type="slide" range="0 0.085" damping="10" solreflimit="0.004 1"/>
        <motor ctrllimited="true" ctrlrange="-5 80" forcelimited="true" forcerange="-5 80"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="1.1 0 1.3" childclass="human">
      <geom name="shoulder_visual" class="visual" type="sphere" size="0.04"/>
      <!-- Rest pose of the hand relative to the shoulder: forward-down, near the body. -->
      <body name="arm_x" pos="-0.25 0 -0.35" gravcomp="1">
        <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
        <joint name="x" class="arm_slide" axis="1 0 0" range="-0.9 0.4"/>
        <body name="arm_y" gravcomp="1">
          <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
          <joint name="y" class="arm_slide" axis="0 1 0" range="-0.6 0.6"/>
          <body name="arm_z" gravcomp="1">
            <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
            <joint name="z" class="arm_slide" axis="0 0 1" range="-0.7 0.7"/>
            <body name="wrist_yaw" gravcomp="1">
              <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
              <joint name="yaw" class="arm_hinge" axis="0 0 1"/>
              <body name="wrist_roll" gravcomp="1">
                <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
                <joint name="roll" class="arm_hinge" axis="1 0 0"/>
                <!-- Pitch is the innermost hinge: palm up (pitch ≈ 90°) is then not the
                     gimbal singularity (that is the middle joint, roll, at ±90°). -->
                <body name="hand" gravcomp="1">
                  <!-- Pitch reaches 2.4 rad: palm up (π/2) tilted toward the person by up
                       to 0.7 rad (touch from below). -->
                  <joint name="pitch" class="arm_hinge" axis="0 1 0" range="-2.4 2.4"/>
                  <!-- Palm: 0.024 × 0.09 × 0.09 m, its face 0.035 m behind the grasp centre.
                       The hand's 0.81 kg is lumped at the grasp centre (the wrist's rotation
                       centre), so a push there meets the same ≈ 1 kg in every direction
                       instead of turning the hand; the inertia is the palm box's about that
                       point: Iyy = Izz = 5.86e-4 + 0.81 · 0.047² = 2.38e-3 kg·m². -->
                  <inertial pos="0 0 0" mass="0.81" diaginertia="1.09e-3 2.38e-3 2.38e-3"/>
                  <geom name="palm" class="collision" type="box" size="0.012 0.045 0.045" pos="0.047 0 0"/>
                  <geom name="palm_visual" class="visual" type="box" size="0.012 0.045 0.045" pos="0.047 0 0"/>
                  <geom name="forearm_visual" class="visual" type="capsule" size="0.03"
                        fromto="0.063 0 0 0.26 0 0"/>
                  <site name="grasp" pos="0 0 0" size="0.005" rgba="1 0 0 1"/>
                  <site name="palm_centre" pos="0.035 0 0" size="0.005" rgba="0 1 0 1"/>
                  <!-- Pads are 0.07 m long (x, from the palm face to the fingertips), so they
                       reach past the middle of deep objects and the pinch contains the
                       object's centre of mass. Thumb pad: inner face at y = -0.085 + q. -->
                  <body name="thumb" pos="0 -0.091 0" gravcomp="1">
                    <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <joint name="thumb" class="pad" axis="0 1 0"/>
                    <geom name="thumb_pad" class="collision" type="box" size="0.035 0.006 0.011"/>
                    <geom name="thumb_visual" class="visual" type="box" size="0.035 0.006 0.011"/>
                  </body>
                  <!-- Finger pads: inner faces at y = +0.085 - q, stacked 21 mm apart in z. -->
                  <body name="index" pos="0 0.091 0.0105" gravcomp="1">
                    <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <joint name="index" class="pad" axis="0 -1 0"/>
                    <geom name="index_pad" class="collision" type="box" size="0.035 0.006 0.009"/>
                    <geom name="index_visual" class="visual" type="box" size="0.035 0.006 0.009"/>
                  </body>
                  <body name="middle" pos="0 0.091 -0.0105" gravcomp="1">
                    <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <joint name="middle" class="pad" axis="0 -1 0"/>
                    <geom name="middle_pad" class="collision" type="box" size="0.035 0.006 0.009"/>
                    <geom name="middle_visual" class="visual" type="box" size="0.035 0.006 0.009"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="x" class="arm_slide" joint="x" ctrlrange="-0.9 0.4"/>
    <position name="y" class="arm_slide" joint="y" ctrlrange="-0.6 0.6"/>
    <position name="z" class="arm_slide" joint="z" ctrlrange="-0.7 0.7"/>
    <position name="yaw" class="arm_hinge" joint="yaw"/>
    <position name="pitch" class="arm_hinge" joint="pitch" ctrlrange="-2.4 2.4"/>
    <position name="roll" class="arm_hinge" joint="roll"/>
    <motor name="thumb" class="pad" joint="thumb"/>
    <motor name="index" class="pad" joint="index"/>
    <motor name="middle" class="pad" joint="middle"/>
  </actuator>
</mujoco>
