<!-- Generated from geofence_mujoco.robots.presets.PRESETS['khepera4'] by geofence_mujoco.physics.robot; do not edit: change the numbers and run python -m geofence_mujoco.physics.robot. Numbers and sources: README.md. -->
<mujoco model="khepera4">
  <compiler autolimits="true" angle="radian"/>
  <default>
    <default class="/">
      <default class="khepera4">
        <joint armature="0" damping="0"/>
        <default class="visual">
          <geom contype="0" conaffinity="0" group="2" density="0"/>
        </default>
        <default class="collision">
          <geom group="3" density="0"/>
        </default>
        <default class="wheel">
          <geom type="cylinder" condim="3" group="3" size="0.021 0.001" material="wheel" friction="1 0.005 0.0001" density="0" zaxis="0 1 0"/>
        </default>
        <default class="caster">
          <geom type="sphere" condim="1" group="3" priority="1" size="0.005" material="caster" friction="0 0 0" density="0"/>
        </default>
        <default class="wheel_hinge">
          <joint type="hinge" axis="0 1 0"/>
        </default>
        <default class="wheel_drive">
          <velocity ctrlrange="-38.7619047619 38.7619047619" ctrllimited="true" forcelimited="true" forcerange="-0.0158 0.0158" kv="0.05"/>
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
    <body name="khepera4" childclass="khepera4" pos="0 0 0" quat="1 0 0 0">
      <freejoint name="root"/>
      <inertial pos="0 0 0.0312" mass="0.52" diaginertia="0.000766024133333 0.000766024133333 0.0012886016"/>
      <camera name="track" fovy="45" pos="-0.5 0 0.4" xyaxes="0 -1 0 0.5948 0 0.8038" mode="trackcom"/>
      <site name="pose" group="5" pos="0 0 0.0312" size="0.005" rgba="1 0 1 1"/>
      <geom name="shell_visual" class="visual" type="cylinder" size="0.0704 0.0265" material="shell" pos="0 0 0.0312"/>
      <geom name="skirt_visual" class="visual" type="cylinder" size="0.0706 0.0055" material="skirt" pos="0 0 0.0102"/>
      <geom name="top_plate_visual" class="visual" type="cylinder" size="0.066 0.0006" material="top_plate" pos="0 0 0.0583"/>
      <geom name="heading_marker_visual" class="visual" type="box" size="0.024 0.007 0.0008" material="heading_marker" pos="0.02 0 0.0592"/>
      <geom name="heading_tip_visual" class="visual" type="box" size="0.0125 0.0125 0.0008" material="heading_marker" pos="0.044 0 0.0592" quat="0.923879532511 0 0 0.382683432365"/>
      <geom name="shell_collision" class="collision" type="cylinder" size="0.0704 0.026" pos="0 0 0.0317"/>
      <geom name="front_caster" class="caster" pos="0.05 0 0.005"/>
      <geom name="back_caster" class="caster" pos="-0.05 0 0.005"/>
      <body name="left_wheel" pos="0 0.0527 0.021">
        <inertial pos="0 0 0" mass="0.01" diaginertia="1.15583333333e-06 2.205e-06 1.15583333333e-06"/>
        <joint name="left_wheel_joint" class="wheel_hinge"/>
        <geom name="left_wheel" class="wheel"/>
        <geom name="left_wheel_visual" class="visual" type="cylinder" size="0.021 0.0035" material="wheel" zaxis="0 1 0"/>
      </body>
      <body name="right_wheel" pos="0 -0.0527 0.021">
        <inertial pos="0 0 0" mass="0.01" diaginertia="1.15583333333e-06 2.205e-06 1.15583333333e-06"/>
        <joint name="right_wheel_joint" class="wheel_hinge"/>
        <geom name="right_wheel" class="wheel"/>
        <geom name="right_wheel_visual" class="visual" type="cylinder" size="0.021 0.0035" material="wheel" zaxis="0 1 0"/>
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
