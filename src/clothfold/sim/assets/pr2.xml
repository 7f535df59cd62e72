<!--
  PR2-like bimanual robot, kinematic model (no cloth, no contacts), for clothfold.sim.kinematics.

  Used for reachability (IK), motion timing and as the source of the arm visuals; in the cloth scene
  the grippers themselves are mocap bodies whose pose is the `*/tcp` site pose of this model.

  Sources of the numbers (all lengths in m, angles in rad):
    * Kinematics, joint axes, joint ranges and joint speed limits: the PR2 URDF as converted in
      rai-robotModels `pr2/pr2_clean.g` (github.com/MarcToussaint/rai-robotModels):
        base_footprint -> torso_lift_joint origin  (-0.05, 0, 0.790675), prismatic z, 0 .. 0.31, 0.013 m/s
        torso_lift_link -> head_pan_joint origin    (-0.01707, 0, 0.38145), hinge z, +-3.007, 6 rad/s
        head_pan_link -> head_tilt_joint origin     (0.068, 0, 0), hinge y, -0.471238 .. 1.39626, 5 rad/s
        torso_lift_link -> {l,r}_shoulder_pan origin (0, +-0.188, 0), hinge z,
                           l: -0.714602 .. 2.2854, r: -2.2854 .. 0.714602, 2.088 rad/s
        shoulder_pan_link -> shoulder_lift origin   (0.1, 0, 0), hinge y, -0.5236 .. 1.3963, 2.082 rad/s
        shoulder_lift_link -> upper_arm_roll        (0, 0, 0), hinge x,
                           l: -0.8 .. 3.9, r: -3.9 .. 0.8, 3.27 rad/s
        upper_arm_roll_link -> elbow_flex origin    (0.4, 0, 0), hinge y, -2.3213 .. 0, 3.3 rad/s
        elbow_flex_link -> forearm_roll             (0, 0, 0), hinge x, continuous, 3.6 rad/s
        forearm_roll_link -> wrist_flex origin      (0.321, 0, 0), hinge y, -2.094 .. 0, 3.078 rad/s
        wrist_flex_link -> wrist_roll               (0, 0, 0), hinge x, continuous, 3.6 rad/s
        wrist_roll_link -> gripper tool frame       (0.18, 0, 0)  (PR2 r_gripper_tool_frame)
        forearm_roll_link -> forearm camera         (0.135, 0, 0.044)
        head_tilt_link -> head_plate_frame          (0.0232, 0, 0.0645);
                          wide stereo l / r         (0.0232, 0.03, 0.098) / (0.0232, -0.06, 0.098)
    * Continuous joints (forearm roll, wrist roll) get the range -4 pi .. 4 pi here (at least
      1.5 turns either way from any wrapped angle; PR2Kinematics.wrap brings them back).
    * Positive shoulder lift moves the arm down, negative elbow / wrist flex bends them upwards
      (rotations about +y), as in the PR2 URDF.

  Deviations (clothfold's choices, not PR2 data):
    * Primitive geoms only; their sizes approximate the PR2 link shapes by eye (no meshes).
      The geoms double as a coarse collision model for PR2Kinematics.collides (arm against
      base / torso / head and against the other arm); the pairs that overlap by construction at
      the joints are excluded in <contact>. Nothing is simulated.
    * The wrist_roll link carries a mount geom that ends 0.095 m beyond the wrist, i.e. 0.085 m
      behind the TCP, where clothfold.grasping.gripper.GripperModel's palm (depth 0.04) begins.
      The fingers and palm belong to the scene's mocap gripper, not to this model.
    * `*/tcp` site: x = approach (PR2 palm x), y = closing (PR2 finger opening direction),
      z = finger height, as in clothfold.interface.
    * head_rgbd: a Kinect-like RGB-D camera 0.05 m above the head plate (the real PR2 of the
      paper used its stereo pairs; the stereo pair below is kept for completeness). fovy values
      are approximate (Kinect v1: 43 deg vertical).
    * Forearm cameras: at the PR2 mount point, rolled as the real ones (image up = forearm +y on
      the left arm, -y on the right), but looking along the forearm x axis (the approach
      direction when the wrist is straight) instead of the real camera's 0.56 rad upward pitch.
    * Joint speed limits are stored as custom numerics `*/velocity_limits` (MJCF has no such
      joint attribute); clothfold.sim.kinematics reads them from here.
    * The defaults (torso lift 0.2 m, head pan 0 and tilt 0.75 rad, the arm home poses) are the
      keyframe `home`; the cloth scene does not include this model, so the keyframe's qpos is
      this model's own (torso lift, head pan, head tilt, left arm, right arm).
-->
<mujoco model="clothfold_pr2">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 0"/>

  <custom>
    <!-- URDF joint speed limits [rad/s], arm joints in chain order (pr2_clean.g `limits[2]`). -->
    <numeric name="left/velocity_limits" data="2.088 2.082 3.27 3.3 3.6 3.078 3.6"/>
    <numeric name="right/velocity_limits" data="2.088 2.082 3.27 3.3 3.6 3.078 3.6"/>
    <!-- torso lift [m/s], head pan, head tilt [rad/s] -->
    <numeric name="torso/velocity_limit" data="0.013"/>
    <numeric name="head/velocity_limits" data="6.0 5.0"/>
  </custom>

  <default>
    <geom contype="1" conaffinity="1" density="500" rgba="0.82 0.82 0.8 1"/>
    <joint damping="1" armature="0.01"/>
    <site group="4"/>
    <default class="dark">
      <geom rgba="0.25 0.25 0.27 1"/>
    </default>
  </default>

  <worldbody>
    <!-- base_footprint at the world origin, facing +x -->
    <body name="base">
      <geom name="base/body" type="box" size="0.334 0.334 0.14" pos="0 0 0.19" class="dark"/>
      <geom name="base/column" type="box" size="0.11 0.13 0.26" pos="-0.1 0 0.58"/>
      <body name="torso" pos="-0.05 0 0.790675">
        <joint name="torso_lift" type="slide" axis="0 0 1" range="0 0.31"/>
        <geom name="torso/body" type="box" size="0.14 0.12 0.24" pos="-0.07 0 -0.02"/>
        <geom name="torso/neck" type="cylinder" size="0.04 0.1" pos="-0.017 0 0.26" class="dark"/>

        <body name="head/pan_link" pos="-0.01707 0 0.38145">
          <joint name="head_pan" axis="0 0 1" range="-3.007 3.007"/>
          <geom name="head/pan" type="cylinder" size="0.06 0.03" pos="0 0 -0.02" class="dark"/>
          <body name="head/tilt_link" pos="0.068 0 0">
            <joint name="head_tilt" axis="0 1 0" range="-0.471238 1.39626"/>
            <geom name="head/box" type="box" size="0.06 0.15 0.05" pos="-0.02 0 0.04"/>
            <geom name="head/stereo" type="box" size="0.02 0.12 0.025" pos="0.0132 0 0.0925"
                  class="dark"/>
            <geom name="head/rgbd" type="box" size="0.02 0.12 0.015" pos="0.0232 0 0.1175"
                  class="dark"/>
            <!-- cameras look along their -z; xyaxes put -z along the link's +x, image up = +z -->
            <camera name="head_rgbd" pos="0.0432 0 0.1175" xyaxes="0 -1 0 0 0 1" fovy="45"/>
            <camera name="head_stereo_left" pos="0.0332 0.03 0.098" xyaxes="0 -1 0 0 0 1"
                    fovy="60"/>
            <camera name="head_stereo_right" pos="0.0332 -0.06 0.098" xyaxes="0 -1 0 0 0 1"
                    fovy="60"/>
          </body>
        </body>

        <!-- left arm -->
        <body name="left/shoulder_pan_link" pos="0 0.188 0">
          <joint name="left/shoulder_pan" axis="0 0 1" range="-0.714602 2.2854"/>
          <geom name="left/shoulder_pan" type="cylinder" size="0.1 0.15" pos="0 0 -0.08"/>
          <body name="left/shoulder_lift_link" pos="0.1 0 0">
            <joint name="left/shoulder_lift" axis="0 1 0" range="-0.5236 1.3963"/>
            <geom name="left/shoulder_lift" type="sphere" size="0.09" class="dark"/>
            <body name="left/upper_arm_link">
              <joint name="left/upper_arm_roll" axis="1 0 0" range="-0.8 3.9"/>
              <geom name="left/upper_arm" type="capsule" size="0.065" fromto="0.08 0 0 0.34 0 0"/>
              <body name="left/elbow_flex_link" pos="0.4 0 0">
                <joint name="left/elbow_flex" axis="0 1 0" range="-2.3213 0"/>
                <geom name="left/elbow_flex" type="cylinder" size="0.055 0.045"
                      zaxis="0 1 0" class="dark"/>
                <body name="left/forearm_link">
                  <joint name="left/forearm_roll" axis="1 0 0" range="-12.566371 12.566371"/>
                  <geom name="left/forearm" type="capsule" size="0.05" fromto="0.07 0 0 0.26 0 0"/>
                  <camera name="left/forearm_cam" pos="0.135 0 0.044" xyaxes="0 0 1 0 1 0"
                          fovy="55"/>
                  <body name="left/wrist_flex_link" pos="0.321 0 0">
                    <joint name="left/wrist_flex" axis="0 1 0" range="-2.094 0"/>
                    <geom name="left/wrist_flex" type="cylinder" size="0.035 0.035"
                          zaxis="0 1 0" class="dark"/>
                    <body name="left/wrist_roll_link">
                      <joint name="left/wrist_roll" axis="1 0 0" range="-12.566371 12.566371"/>
                      <geom name="left/wrist_mount" type="cylinder" size="0.035 0.0475"
                            pos="0.0475 0 0" zaxis="1 0 0"/>
                      <site name="left/tcp" pos="0.18 0 0" size="0.01"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>

        <!-- right arm: the left arm mirrored in y (pan and roll ranges mirrored) -->
        <body name="right/shoulder_pan_link" pos="0 -0.188 0">
          <joint name="right/shoulder_pan" axis="0 0 1" range="-2.2854 0.714602"/>
          <geom name="right/shoulder_pan" type="cylinder" size="0.1 0.15" pos="0 0 -0.08"/>
          <body name="right/shoulder_lift_link" pos="0.1 0 0">
            <joint name="right/shoulder_lift" axis="0 1 0" range="-0.5236 1.3963"/>
            <geom name="right/shoulder_lift" type="sphere" size="0.09" class="dark"/>
            <body name="right/upper_arm_link">
              <joint name="right/upper_arm_roll" axis="1 0 0" range="-3.9 0.8"/>
              <geom name="right/upper_arm" type="capsule" size="0.065" fromto="0.08 0 0 0.34 0 0"/>
              <body name="right/elbow_flex_link" pos="0.4 0 0">
                <joint name="right/elbow_flex" axis="0 1 0" range="-2.3213 0"/>
                <geom name="right/elbow_flex" type="cylinder" size="0.055 0.045"
                      zaxis="0 1 0" class="dark"/>
                <body name="right/forearm_link">
                  <joint name="right/forearm_roll" axis="1 0 0" range="-12.566371 12.566371"/>
                  <geom name="right/forearm" type="capsule" size="0.05" fromto="0.07 0 0 0.26 0 0"/>
                  <camera name="right/forearm_cam" pos="0.135 0 0.044" xyaxes="0 0 -1 0 -1 0"
                          fovy="55"/>
                  <body name="right/wrist_flex_link" pos="0.321 0 0">
                    <joint name="right/wrist_flex" axis="0 1 0" range="-2.094 0"/>
                    <geom name="right/wrist_flex" type="cylinder" size="0.035 0.035"
                          zaxis="0 1 0" class="dark"/>
                    <body name="right/wrist_roll_link">
                      <joint name="right/wrist_roll" axis="1 0 0" range="-12.566371 12.566371"/>
                      <geom name="right/wrist_mount" type="cylinder" size="0.035 0.0475"
                            pos="0.0475 0 0" zaxis="1 0 0"/>
                      <site name="right/tcp" pos="0.18 0 0" size="0.01"/>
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
    <!-- geoms that overlap by construction next to a joint -->
    <exclude body1="base" body2="torso"/>
    <exclude body1="base" body2="left/shoulder_pan_link"/>
    <exclude body1="torso" body2="left/shoulder_lift_link"/>
    <exclude body1="left/shoulder_pan_link" body2="left/upper_arm_link"/>
    <exclude body1="left/upper_arm_link" body2="left/forearm_link"/>
    <exclude body1="left/forearm_link" body2="left/wrist_roll_link"/>
    <exclude body1="base" body2="right/shoulder_pan_link"/>
    <exclude body1="torso" body2="right/shoulder_lift_link"/>
    <exclude body1="right/shoulder_pan_link" body2="right/upper_arm_link"/>
    <exclude body1="right/upper_arm_link" body2="right/forearm_link"/>
    <exclude body1="right/forearm_link" body2="right/wrist_roll_link"/>
  </contact>

  <keyframe>
    <!-- the defaults: qpos = torso lift [m]; head pan, tilt [rad]; left arm, right arm [rad]
         (joints in ARM_JOINTS order) -->
    <key name="home"
         qpos="0.2
               0.0 0.75
               1.15 0.3 1.57 -1.95 -2.95 -0.8 1.7
               -1.15 0.3 -1.57 -1.95 2.95 -0.8 -1.7"/>
  </keyframe>
</mujoco>
