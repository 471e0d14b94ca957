<!-- Generated from geofence_mujoco.robots.presets.PRESETS['turtlebot3_burger'] by geofence_mujoco.physics.robot; do not edit: change the numbers and run python -m geofence_mujoco.physics.robot. Numbers and sources: README.md. -->
<mujoco model="turtlebot3_burger">
  <compiler autolimits="true" angle="radian"/>
  <default>
    <default class="/">
      <default class="turtlebot3_burger">
        <joint armature="0" damping="0"/>
        <default class="visual">
          <geom contype="0" conaffinity="0" group="2" density="0"/>
        </default>
        <default class="collision">
          <geom group="3" density="0"/>
        </default>
        <default class="wheel">
          <geom type="cylinder" condim="3" group="3" size="0.033 0.00157142857143" material="wheel" friction="1 0.005 0.0001" density="0" zaxis="0 1 0"/>
        </default>
        <default class="caster">
          <geom type="sphere" condim="1" group="3" priority="1" size="0.00785714285714" material="caster" friction="0 0 0" density="0"/>
        </default>
        <default class="wheel_hinge">
          <joint type="hinge" axis="0 1 0"/>
        </default>
        <default class="wheel_drive">
          <velocity ctrlrange="-6.66666666667 6.66666666667" ctrllimited="true" forcelimited="true" forcerange="-0.0459788359788 0.0459788359788" kv="0.228647014361"/>
        </default>
      </default>
    </default>
  </default>
  <asset>
    <material name="shell" class="/" rgba="0.16 0.17 0.19 1"/>
    <material name="top_plate" class="/" rgba="0.3 0.31 0.33 1"/>
    <material name="skirt" class="/" rgba="0.2 0.25 0.75 1"/>
    <material name="heading_marker" class="/" rgba="1 0.78 0.05 1"/>
    <material name="wheel" class="/" rgba="0.2 0.2 0.8 1"/>
    <material name="caster" class="/" rgba="0.9 0.9 0.9 1"/>
  </asset>
  <worldbody>
    <body name="turtlebot3_burger" childclass="turtlebot3_burger" pos="0 0 0" quat="1 0 0 0">
      <freejoint name="root"/>
      <inertial pos="0 0 0.0996928571429" mass="0.962962962963" diaginertia="0.00538917684177 0.00538917684177 0.00530833333333"/>
      <camera name="track" fovy="45" pos="-0.5 0 0.4" xyaxes="0 -1 0 0.5948 0 0.8038" mode="trackcom"/>
      <site name="pose" group="5" pos="0 0 0.0996928571429" size="0.005" rgba="1 0 1 1"/>
      <geom name="shell_visual" class="visual" type="cylinder" size="0.105 0.0923071428571" material="shell" pos="0 0 0.0996928571429"/>
      <geom name="skirt_visual" class="visual" type="cylinder" size="0.105298295455 0.018301559792" material="skirt" pos="0 0 0.0339410745234"/>
      <geom name="top_plate_visual" class="visual" type="cylinder" size="0.0984375 0.00199653379549" material="top_plate" pos="0 0 0.193996533795"/>
      <geom name="heading_marker_visual" class="visual" type="box" size="0.0357954545455 0.0104403409091 0.00266204506066" material="heading_marker" pos="0.0298295454545 0 0.196991334489"/>
      <geom name="heading_tip_visual" class="visual" type="box" size="0.0186434659091 0.0186434659091 0.00266204506066" material="heading_marker" pos="0.065625 0 0.196991334489" quat="0.923879532511 0 0 0.382683432365"/>
      <geom name="shell_collision" class="collision" type="cylinder" size="0.105 0.0915214285714" pos="0 0 0.100478571429"/>
      <geom name="front_caster" class="caster" pos="0.0745738636364 0 0.00785714285714"/>
      <geom name="back_caster" class="caster" pos="-0.0745738636364 0 0.00785714285714"/>
      <body name="left_wheel" pos="0 0.08 0.033">
        <inertial pos="0 0 0" mass="0.0185185185185" diaginertia="5.28555681532e-06 1.00833333333e-05 5.28555681532e-06"/>
        <joint name="left_wheel_joint" class="wheel_hinge"/>
        <geom name="left_wheel" class="wheel"/>
        <geom name="left_wheel_visual" class="visual" type="cylinder" size="0.033 0.0055" material="wheel" zaxis="0 1 0"/>
      </body>
      <body name="right_wheel" pos="0 -0.08 0.033">
        <inertial pos="0 0 0" mass="0.0185185185185" diaginertia="5.28555681532e-06 1.00833333333e-05 5.28555681532e-06"/>
        <joint name="right_wheel_joint" class="wheel_hinge"/>
        <geom name="right_wheel" class="wheel"/>
        <geom name="right_wheel_visual" class="visual" type="cylinder" size="0.033 0.0055" material="wheel" zaxis="0 1 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="left_wheel" class="wheel_drive" joint="left_wheel_joint"/>
    <velocity name="right_wheel" class="wheel_drive" joint="right_wheel_joint"/>
  </actuator>
  <sensor>
    <jointvel name="left_wheel_vel" joint="left_wheel_joint"/>
    <jointvel name="right_wheel_vel" joint="right_wheel_joint"/>
    <framepos name="pose_pos" objtype="site" objname="pose"/>
    <framequat name="pose_quat" objtype="site" objname="pose"/>
  </sensor>
</mujoco>
