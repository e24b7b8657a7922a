<mujoco model="husky">
  <!--
    Clearpath Husky A200-like skid-steer base, written from public numbers (see README.md).
    Frame: x forward, y left, z up. The chassis body origin sits on the wheel axle plane,
    r = 0.1651 m above the ground in the home keyframe.
  -->
  <compiler angle="radian" autolimits="true"/>

  <option integrator="implicitfast" timestep="0.002" cone="elliptic"/>

  <default>
    <default class="husky">
      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom type="box" group="3" density="0" condim="3" friction="1.0 0.005 0.0001"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" damping="0.05" armature="1.0" frictionloss="0"/>
        <!--
          Velocity servo: force = kv * (u - qvel), kv = 400 N m s/rad, where u is the wheel
          speed command [rad/s] passed through a first-order filter (time constant 20 ms,
          one control tick, as a motor driver ramps its set-point); forcerange [N m] is the
          wheel torque limit. Same as <velocity kv="400"> plus dyntype="filterexact".
        -->
        <general dyntype="filterexact" dynprm="0.02" gaintype="fixed" gainprm="400"
                 biastype="affine" biasprm="0 0 -400" forcerange="-40 40" ctrlrange="-7 7"/>
        <default class="wheel_visual">
          <geom type="cylinder" size="0.1651 0.05715" euler="1.5708 0 0" contype="0"
                conaffinity="0" group="2" density="0" material="tyre"/>
        </default>
        <default class="wheel_collision">
          <geom type="cylinder" size="0.1651 0.05715" euler="1.5708 0 0" group="3"
                density="0" condim="3" priority="1" friction="1.0 0.005 0.0001"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="husky_yellow" rgba="0.98 0.76 0.05 1"/>
    <material name="husky_black" rgba="0.12 0.12 0.12 1"/>
    <material name="tyre" rgba="0.08 0.08 0.08 1"/>
    <material name="plate" rgba="0.35 0.35 0.37 1"/>
  </asset>

  <worldbody>
    <body name="chassis" pos="0 0 0.1651" childclass="husky">
      <freejoint name="root"/>
      <!-- URDF base_link: 46.034 kg, principal inertia [kg m^2]. -->
      <inertial pos="0 0 0.0" mass="46.034" diaginertia="0.6022 1.7386 2.0296"/>
      <geom name="chassis_collision" class="collision" size="0.4935 0.2855 0.124" pos="0 0 0.089"/>
      <geom name="chassis_body" class="visual" size="0.4935 0.2 0.1" pos="0 0 0.065"
            material="husky_black"/>
      <geom name="top_plate" class="visual" size="0.39 0.27 0.012" pos="0 0 0.2" material="plate"/>
      <geom name="front_bumper" class="visual" size="0.03 0.3 0.04" pos="0.47 0 0.06"
            material="husky_yellow"/>
      <geom name="rear_bumper" class="visual" size="0.03 0.3 0.04" pos="-0.47 0 0.06"
            material="husky_yellow"/>
      <geom name="left_fender" class="visual" size="0.42 0.04 0.012" pos="0 0.3 0.18"
            material="husky_yellow"/>
      <geom name="right_fender" class="visual" size="0.42 0.04 0.012" pos="0 -0.3 0.18"
            material="husky_yellow"/>
      <geom name="lidar_housing" class="visual" type="cylinder" size="0.05 0.044"
            pos="0 0 0.256" material="husky_black"/>
      <site name="imu" pos="0 0 0.1" size="0.02" group="4"/>
      <!-- Planar lidar: optical centre 0.26 m above the axle plane (0.425 m above the floor
           at rest); x forward. Rays are cast from this site (camp_mujoco.sim.lidar). -->
      <site name="lidar" pos="0 0 0.26" size="0.02" group="4"/>
      <camera name="follow" mode="trackcom" pos="-3.2 0 2.2" xyaxes="0 -1 0 0.57 0 0.82"
              fovy="60"/>
      <camera name="top_down" mode="trackcom" pos="0 0 9" xyaxes="1 0 0 0 1 0" fovy="60"/>
      <body name="left_front_wheel" pos="0.256 0.2775 0">
        <inertial pos="0 0 0" mass="2.637" diaginertia="0.02084 0.03594 0.02084"/>
        <joint name="left_front_wheel" class="wheel"/>
        <geom name="left_front_wheel_visual" class="wheel_visual"/>
        <geom name="left_front_wheel_collision" class="wheel_collision"/>
      </body>
      <body name="left_rear_wheel" pos="-0.256 0.2775 0">
        <inertial pos="0 0 0" mass="2.637" diaginertia="0.02084 0.03594 0.02084"/>
        <joint name="left_rear_wheel" class="wheel"/>
        <geom name="left_rear_wheel_visual" class="wheel_visual"/>
        <geom name="left_rear_wheel_collision" class="wheel_collision"/>
      </body>
      <body name="right_front_wheel" pos="0.256 -0.2775 0">
        <inertial pos="0 0 0" mass="2.637" diaginertia="0.02084 0.03594 0.02084"/>
        <joint name="right_front_wheel" class="wheel"/>
        <geom name="right_front_wheel_visual" class="wheel_visual"/>
        <geom name="right_front_wheel_collision" class="wheel_collision"/>
      </body>
      <body name="right_rear_wheel" pos="-0.256 -0.2775 0">
        <inertial pos="0 0 0" mass="2.637" diaginertia="0.02084 0.03594 0.02084"/>
        <joint name="right_rear_wheel" class="wheel"/>
        <geom name="right_rear_wheel_visual" class="wheel_visual"/>
        <geom name="right_rear_wheel_collision" class="wheel_collision"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="left_front_wheel" joint="left_front_wheel" class="wheel"/>
    <general name="left_rear_wheel" joint="left_rear_wheel" class="wheel"/>
    <general name="right_front_wheel" joint="right_front_wheel" class="wheel"/>
    <general name="right_rear_wheel" joint="right_rear_wheel" class="wheel"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <jointpos name="left_front_wheel_encoder" joint="left_front_wheel"/>
    <jointpos name="left_rear_wheel_encoder" joint="left_rear_wheel"/>
    <jointpos name="right_front_wheel_encoder" joint="right_front_wheel"/>
    <jointpos name="right_rear_wheel_encoder" joint="right_rear_wheel"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0.1651 1 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
