<?xml version="1.0" encoding="utf-8"?>
<!-- A small arm for dynid's MJCF tests (written for them, no third-party content): default
     classes and a childclass, angles in degrees, a tilted gravity, a joint away from its body
     origin, an unaligned hinge axis, a body whose inertia comes from its geoms, a welded tool,
     a slide joint (a gripper to lock), motors, a general and a position actuator. -->
<mujoco model="arm5">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.001" gravity="0.4 -0.3 -9.7"/>

  <default>
    <joint damping="0.8" armature="0.02"/>
    <geom rgba="0.7 0.7 0.7 1"/>
    <default class="big">
      <joint armature="0.15" damping="2.5" frictionloss="0.4"/>
      <motor ctrlrange="-60 60"/>
      <default class="big_limited">
        <joint range="-150 150"/>
      </default>
    </default>
    <default class="wrist">
      <joint axis="0 1 0" damping="0.3"/>
      <position kp="50" forcerange="-12 12"/>
    </default>
  </default>

  <asset>
    <material name="grey" rgba="0.5 0.5 0.5 1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 2"/>
    <geom name="floor" type="plane" size="2 2 0.1" material="grey"/>
    <body name="base" pos="0 0 0.1">
      <inertial mass="5" pos="0 0 0" diaginertia="0.05 0.05 0.05"/>
      <geom type="cylinder" size="0.08 0.05"/>
      <body name="link1" pos="0 0 0.1" euler="0 0 30">
        <joint name="shoulder_yaw" class="big" axis="0 0 1" range="-170 170"/>
        <inertial mass="4" pos="0.02 0.01 0.1" quat="0.9 0.1 0.3 0.2"
            diaginertia="0.04 0.035 0.02"/>
        <geom type="cylinder" size="0.05 0.1" pos="0 0 0.1"/>
        <body name="link2" pos="0 0.05 0.2" childclass="big_limited">
          <!-- the joint sits 3 cm above the body origin -->
          <joint name="shoulder_pitch" pos="0 0 0.03" axis="0 1 0"/>
          <inertial mass="3" pos="0.2 0 0.01" fullinertia="0.01 0.08 0.075 0.001 -0.002 0.0005"/>
          <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04"/>
          <body name="link3" pos="0.4 0 0">
            <joint name="elbow" axis="0.2 1 0.1" range="-120 140"/>
            <geom type="box" size="0.15 0.03 0.03" pos="0.15 0 0" density="800"/>
            <geom type="sphere" size="0.04" pos="0.3 0 0" mass="0.5"/>
            <body name="link4" pos="0.3 0 0">
              <joint name="wrist" class="wrist" range="-90 90"/>
              <inertial mass="1.5" pos="0.05 0.01 0" euler="10 20 30"
                  diaginertia="0.004 0.0035 0.003"/>
              <body name="tool" pos="0.1 0 0">
                <inertial mass="0.1" pos="0.02 0 0" diaginertia="0.0001 0.0001 0.00008"/>
                <site name="tcp" pos="0.05 0 0"/>
              </body>
              <body name="finger" pos="0.12 0 0">
                <joint name="gripper" type="slide" axis="1 0 0" range="0 0.05"
                    actuatorfrcrange="-20 20"/>
                <inertial mass="0.05" pos="0.01 0 0" diaginertia="0.00005 0.00005 0.00004"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="m_yaw" joint="shoulder_yaw" class="big" gear="2"/>
    <motor name="m_pitch" joint="shoulder_pitch" class="big" gear="1.5" forcerange="-50 50"/>
    <general name="g_elbow" joint="elbow" forcerange="-30 30"/>
    <position name="p_wrist" joint="wrist" class="wrist"/>
  </actuator>

  <sensor>
    <jointpos name="elbow_pos" joint="elbow"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 30 -45 10 0.01"/>
  </keyframe>
</mujoco>
