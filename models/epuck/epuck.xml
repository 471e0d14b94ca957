<!-- Generated from geofence_mujoco.robots.presets.PRESETS['epuck'] by geofence_mujoco.physics.robot; do not edit: change the numbers and run python -m geofence_mujoco.physics.robot. Numbers and sources: README.md. -->
<mujoco model="epuck">
  <compiler autolimits="true" angle="radian"/>
  <default>
    <default class="/">
      <default class="epuck">
        <joint armature="0" damping="0"/>
        <default class="visual">
          <geom contype="0" conaffinity="0" group="2" density="0"/>
        </default>
        <default class="collision">
          <geom group="3" density="0"/>
        </default>
        <default class="wheel">
          <geom type="cylinder" condim="3" group="3" size="0.0205 0.00097619047619" material="wheel" friction="1 0.005 0.0001" density="0" zaxis="0 1 0"/>
        </default>
        <default class="caster">
          <geom type="sphere" condim="1" group="3" priority="1" size="0.00488095238095" material="caster" friction="0 0 0" density="0"/>
        </default>
        <default class="wheel_hinge">
          <joint type="hinge" axis="0 1 0"/>
        </default>
        <default class="wheel_drive">
          <velocity ctrlrange="-6.28292682927 6.28292682927" ctrllimited="true" forcelimited="true" forcerange="-0.00428439153439 0.00428439153439" kv="0.0132353867473"/>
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
    <body name="epuck" childclass="epuck" pos="0 0 0" quat="1 0 0 0">
      <freejoint name="root"/>
      <inertial pos="0 0 0.024794047619" mass="0.144444444444" diaginertia="6.90940616707e-05 6.90940616707e-05 9.88722222222e-05"/>
      <camera name="track" fovy="45" pos="-0.5 0 0.4" xyaxes="0 -1 0 0.5948 0 0.8038" mode="trackcom"/>
      <site name="pose" group="5" pos="0 0 0.024794047619" size="0.005" rgba="1 0 1 1"/>
      <geom name="shell_visual" class="visual" type="cylinder" size="0.037 0.020205952381" material="shell" pos="0 0 0.024794047619"/>
      <geom name="skirt_visual" class="visual" type="cylinder" size="0.0371051136364 0.00428942807626" material="skirt" pos="0 0 0.00795493934142"/>
      <geom name="top_plate_visual" class="visual" type="cylinder" size="0.0346875 0.000467937608319" material="top_plate" pos="0 0 0.0454679376083"/>
      <geom name="heading_marker_visual" class="visual" type="box" size="0.0126136363636 0.00367897727273 0.000623916811092" material="heading_marker" pos="0.0105113636364 0 0.0461698440208"/>
      <geom name="heading_tip_visual" class="visual" type="box" size="0.00656960227273 0.00656960227273 0.000623916811092" material="heading_marker" pos="0.023125 0 0.0461698440208" quat="0.923879532511 0 0 0.382683432365"/>
      <geom name="shell_collision" class="collision" type="cylinder" size="0.037 0.0197178571429" pos="0 0 0.0252821428571"/>
      <geom name="front_caster" class="caster" pos="0.0262784090909 0 0.00488095238095"/>
      <geom name="back_caster" class="caster" pos="-0.0262784090909 0 0.00488095238095"/>
      <body name="left_wheel" pos="0 0.0265 0.0205">
        <inertial pos="0 0 0" mass="0.00277777777778" diaginertia="3.05958023642e-07 5.83680555556e-07 3.05958023642e-07"/>
        <joint name="left_wheel_joint" class="wheel_hinge"/>
        <geom name="left_wheel" class="wheel"/>
        <geom name="left_wheel_visual" class="visual" type="cylinder" size="0.0205 0.00341666666667" material="wheel" zaxis="0 1 0"/>
      </body>
      <body name="right_wheel" pos="0 -0.0265 0.0205">
        <inertial pos="0 0 0" mass="0.00277777777778" diaginertia="3.05958023642e-07 5.83680555556e-07 3.05958023642e-07"/>
        <joint name="right_wheel_joint" class="wheel_hinge"/>
        <geom name="right_wheel" class="wheel"/>
        <geom name="right_wheel_visual" class="visual" type="cylinder" size="0.0205 0.00341666666667" material="wheel" zaxis="0 1 0"/>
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
