<mujoco model="khepera4">
  <!--
    K-Team Khepera IV differential-drive robot. Every number is listed with its source in README.md.
    Frame: origin on the floor under the wheel axle midpoint, +x forward, +y left, +z up.
  -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="khepera4">
      <joint damping="0" armature="0"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom group="3" density="0"/>
      </default>
      <default class="wheel">
        <geom type="cylinder" size="0.021 0.001" zaxis="0 1 0" condim="3" friction="1.0 0.005 0.0001"
          group="3" density="0" material="wheel"/>
      </default>
      <default class="caster">
        <geom type="sphere" size="0.005" condim="1" priority="1" friction="0 0 0" group="3" density="0"
          material="caster"/>
      </default>
      <default class="wheel_hinge">
        <joint type="hinge" axis="0 1 0"/>
      </default>
      <default class="wheel_drive">
        <velocity kv="0.05" ctrllimited="true" ctrlrange="-38.761905 38.761905" forcelimited="true"
          forcerange="-0.0158 0.0158"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="shell" rgba="0.16 0.17 0.19 1"/>
    <material name="top_plate" rgba="0.30 0.31 0.33 1"/>
    <material name="skirt" rgba="0.20 0.25 0.75 1"/>
    <material name="heading_marker" rgba="1.0 0.78 0.05 1"/>
    <material name="wheel" rgba="0.20 0.20 0.80 1"/>
    <material name="caster" rgba="0.90 0.90 0.90 1"/>
  </asset>

  <worldbody>
    <body name="khepera4" childclass="khepera4">
      <freejoint name="root"/>
      <inertial pos="0 0 0.0312" mass="0.52" diaginertia="0.000766024 0.000766024 0.001288602"/>
      <camera name="track" mode="trackcom" pos="-0.5 0 0.4" xyaxes="0 -1 0 0.5948 0 0.8038" fovy="45"/>
      <site name="pose" pos="0 0 0.0312" size="0.005" group="5" rgba="1 0 1 1"/>

      <geom name="shell_visual" class="visual" type="cylinder" size="0.0704 0.0265" pos="0 0 0.0312"
        material="shell"/>
      <geom name="skirt_visual" class="visual" type="cylinder" size="0.0706 0.0055" pos="0 0 0.0102"
        material="skirt"/>
      <geom name="top_plate_visual" class="visual" type="cylinder" size="0.066 0.0006" pos="0 0 0.0583"
        material="top_plate"/>
      <geom name="heading_marker_visual" class="visual" type="box" size="0.024 0.007 0.0008"
        pos="0.020 0 0.0592" material="heading_marker"/>
      <geom name="heading_tip_visual" class="visual" type="box" size="0.0125 0.0125 0.0008"
        pos="0.044 0 0.0592" quat="0.92388 0 0 0.382683" material="heading_marker"/>

      <geom name="shell_collision" class="collision" type="cylinder" size="0.0704 0.026"
        pos="0 0 0.0317"/>

      <geom name="front_caster" class="caster" pos="0.05 0 0.005"/>
      <geom name="back_caster" class="caster" pos="-0.05 0 0.005"/>

      <body name="left_wheel" pos="0 0.0527 0.021">
        <inertial pos="0 0 0" mass="0.01" diaginertia="1.1558e-6 2.205e-6 1.1558e-6"/>
        <joint name="left_wheel_joint" class="wheel_hinge"/>
        <geom name="left_wheel" class="wheel"/>
        <geom name="left_wheel_visual" class="visual" type="cylinder" size="0.021 0.0035" zaxis="0 1 0"
          material="wheel"/>
      </body>
      <body name="right_wheel" pos="0 -0.0527 0.021">
        <inertial pos="0 0 0" mass="0.01" diaginertia="1.1558e-6 2.205e-6 1.1558e-6"/>
        <joint name="right_wheel_joint" class="wheel_hinge"/>
        <geom name="right_wheel" class="wheel"/>
        <geom name="right_wheel_visual" class="visual" type="cylinder" size="0.021 0.0035" zaxis="0 1 0"
          material="wheel"/>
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
