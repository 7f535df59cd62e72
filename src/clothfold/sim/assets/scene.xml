<!--
  clothfold base scene: table, lights, floor, the head camera carrier.

  clothfold.sim.scene.build_scene() parses this file, adds the flex T-shirt, the two mocap
  grippers (palm + two finger boxes + forearm camera + pre-declared grasp `connect` slots) and
  fills the option / visual values from a SimConfig. Values written here are defaults that the
  builder overwrites; edit SimConfig, not this file.
-->
<mujoco model="clothfold">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="discrete" solver="CG" tolerance="1e-6" iterations="100"/>
  <size memory="200M"/>
  <statistic center="0.6 0 1.0" extent="2"/>
  <visual>
    <global offwidth="640" offheight="480" fovy="50"/>
    <quality shadowsize="2048" offsamples="4"/>
    <map znear="0.005" zfar="5"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.55 0.55 0.55" rgb2="0.5 0.5 0.5"
             width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8" specular="0"/>
    <material name="table" rgba="0.55 0.42 0.3 1" specular="0.05"/>
    <material name="gripper" rgba="0.25 0.25 0.28 1" specular="0.2"/>
    <material name="pad" rgba="0.15 0.15 0.15 1" specular="0.1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="3 3 0.1" material="floor" contype="1" conaffinity="1"/>
    <light name="key" pos="0.2 -0.9 2.4" dir="0.25 0.45 -0.85" directional="false"
           diffuse="0.75 0.75 0.75" specular="0.1 0.1 0.1" castshadow="true" cutoff="60"
           exponent="2"/>
    <light name="fill" pos="1.6 0.8 2.2" dir="-0.5 -0.3 -0.8" directional="true"
           diffuse="0.25 0.25 0.25" specular="0 0 0" castshadow="false"/>
    <body name="table" pos="0.75 0 0.3">
      <geom name="table_top" type="box" size="0.3 0.6 0.3" material="table" condim="3"
            friction="0.8 0.005 0.0001"/>
    </body>
    <body name="head_camera" mocap="true" pos="0 0 1.55">
      <camera name="head" mode="fixed" fovy="50"/>
    </body>
  </worldbody>
</mujoco>
