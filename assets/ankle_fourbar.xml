<!--
  ankle_fourbar.xml: a 2-DOF humanoid parallel ankle ("two pitch motors through closed four-bar
  linkages", a 2-RSU mechanism) on a test stand, after Park et al., Fig. 2.

  Frames and conventions
    World = shank frame, origin at the ankle centre O (the intersection of the pitch and roll
    axes), x forward, y to the left, z up. Angles in radians (compiler angle="radian").
    Joint vectors are (ankle_pitch, ankle_roll); actuator vectors are (motor_left, motor_right).

  Mechanism
    - The shank is welded to the world (the leg hangs in a stand; the foot is free; gravity on).
    - The foot hangs from the shank on a passive universal joint at O: hinge ankle_pitch about
      the shank y axis, then hinge ankle_roll about the pitched x axis, so the foot orientation
      is R = Ry(pitch) Rx(roll).
    - Two motors sit on the shank at different heights, both turning about axes parallel to the
      pitch axis (hinges motor_left, motor_right). At zero angle each crank points straight
      back (-x) and each rod hangs vertically down to the foot: the cranks are at 90 degrees to
      the rods, far from dead centre, and the loops are closed at qpos0 (no keyframe needed).
    - Each rod is a body on a ball joint at the crank tip; its lower end is tied to a ball
      point on the foot by an equality <connect> (site to site): spherical ends at both sides.
    - Both motors the same way pitch the foot; opposite ways roll it.

  Dimensions (see ../shared/ankle-mechanism.md for the ranges seen on real ankles)
    crank radius                   43 mm, both legs          (Booster T1: 43 mm)
    motor axis heights above O     184 mm (left), 124 mm (right)  (T1: 184 and 124 mm)
    motor axes' x position         +8 mm = foot ball x (-35 mm) + crank radius, so rods hang
                                   vertically at qpos0
    foot ball points               35 mm behind O, 30 mm to each side, at the height of O
                                   (typical: 20-55 mm behind, 15-45 mm aside)
    rod lengths                    184 mm (left), 124 mm (right): motor height minus the ball
                                   height (T1: 180 and 120 mm); the two rods differ, so the
                                   mechanism is not symmetric
    pitch range                    -0.87 .. +0.52 rad   (typical: -0.87 .. +0.35..0.52)
    roll range                     -0.35 .. +0.35 rad   (typical: +/-0.26 .. +/-0.44); chosen
                                   so that no crank comes closer than ~28 degrees to dead
                                   centre anywhere in the range
    motor torque limit             45 N m               (typical: 40-50 N m)
    reflected rotor inertia        0.03 kg m^2 as armature on each crank hinge
    masses                         foot 1.0 kg, cranks 0.15 kg, rods 0.06 kg (aluminium and
                                   carbon parts of an adult-scale ankle); inertias from geoms
    damping                        motors 0.05 N m s/rad (bearings and gearbox), ankle hinges
                                   0.02 N m s/rad; rod spin about its own axis (free with two
                                   ball ends) gets armature 1e-4 and damping 1e-3
  The Rust code reads every one of these numbers from the compiled model (body, site and joint
  positions); nothing is repeated in code.

  Simulation
    1 kHz, Newton solver with a tight tolerance, implicitfast integrator, contacts disabled
    (nothing touches on a stand). The loop equalities are stiff: solref time constant 2 ms
    (2 x timestep) and solimp 0.9999 0.9999 0.001, which keeps the loop closed to a few
    hundredths of a millimetre while tracking (see `ankle-mppi inspect`).
-->
<mujoco model="ankle_fourbar">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" solver="Newton" iterations="100"
          tolerance="1e-10" ls_iterations="50">
    <flag contact="disable"/>
  </option>

  <!-- Looks only (`ankle-mppi render`): none of the visual, asset or material settings, nor
       the geoms marked visual-only below, changes the dynamics. Visual-only geoms collide
       with nothing (the default class) and weigh nothing (mass 0; every body's mass and
       inertia come from the geoms with explicit masses, as before), and the committed traces
       stay byte-identical. offwidth/offheight bound the size of a rendered panel. -->
  <visual>
    <global azimuth="-50" elevation="-12" offwidth="1920" offheight="1080"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.1 0.1 0.1"/>
    <quality shadowsize="1024"/>
    <rgba haze="0.92 0.94 0.97 1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.97 0.98 1" rgb2="0.82 0.86 0.92"
             width="64" height="64"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.86 0.87 0.89"
             rgb2="0.78 0.79 0.82" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8"/>
    <material name="stand" rgba="0.42 0.44 0.48 1" specular="0.3" shininess="0.4"/>
    <material name="shank" rgba="0.72 0.73 0.76 1" specular="0.6" shininess="0.6"/>
    <material name="housing" rgba="0.18 0.19 0.22 1" specular="0.4" shininess="0.5"/>
    <material name="crank" rgba="0.93 0.50 0.08 1" specular="0.5" shininess="0.5"/>
    <material name="rod" rgba="0.10 0.62 0.55 1" specular="0.6" shininess="0.7"/>
    <material name="bracket" rgba="0.62 0.64 0.68 1" specular="0.5" shininess="0.5"/>
    <material name="foot" rgba="0.20 0.42 0.82 1" specular="0.3" shininess="0.3"/>
    <material name="tread" rgba="0.12 0.13 0.16 1" specular="0.1"/>
    <material name="marker" rgba="0.1 0.9 0.2 1" emission="1" specular="0"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="crank">
      <geom type="capsule" size="0.008" material="crank"/>
      <joint type="hinge" axis="0 1 0" armature="0.03" damping="0.05"/>
    </default>
    <default class="rod">
      <geom type="capsule" size="0.005" material="rod"/>
      <joint type="ball" armature="0.0001" damping="0.001"/>
    </default>
    <!-- Looks only: no collision (above), no mass. -->
    <default class="visual">
      <geom mass="0"/>
    </default>
    <default class="loop">
      <equality solref="0.002 1" solimp="0.9999 0.9999 0.001"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="-0.4 0.6 1.0" dir="0.4 -0.6 -1.0" diffuse="0.55 0.55 0.55"
           castshadow="true"/>
    <light name="fill" pos="0.6 -0.4 0.5" dir="-0.6 0.4 -0.5" diffuse="0.2 0.2 0.22"
           castshadow="false"/>
    <!-- The test stand, looks only: floor, base, post and the clamp that holds the shank. -->
    <geom name="floor" class="visual" type="plane" pos="0 0 -0.16" size="0.6 0.6 0.01"
          material="floor"/>
    <geom name="stand_base" class="visual" type="box" pos="0.04 -0.24 -0.15" size="0.14 0.05 0.01"
          material="stand"/>
    <geom name="stand_post" class="visual" type="capsule" fromto="0.04 -0.24 -0.14 0.04 -0.24 0.36"
          size="0.015" material="stand"/>
    <geom name="stand_arm" class="visual" type="capsule" fromto="0.04 -0.24 0.36 0 0 0.36"
          size="0.012" material="stand"/>
    <geom name="stand_clamp" class="visual" type="cylinder" fromto="0 0 0.30 0 0 0.37"
          size="0.026" material="stand"/>
    <body name="shank" pos="0 0 0">
      <geom name="shank_tube" type="capsule" fromto="0 0 0.03 0 0 0.32" size="0.02"
            mass="2.0" material="shank"/>
      <geom name="motor_housing_left" type="cylinder" pos="0.008 0.030 0.184"
            zaxis="0 1 0" size="0.03 0.012" mass="0.5" material="housing"/>
      <geom name="motor_housing_right" type="cylinder" pos="0.008 -0.030 0.124"
            zaxis="0 1 0" size="0.03 0.012" mass="0.5" material="housing"/>

      <body name="crank_left" pos="0.008 0.030 0.184">
        <joint name="motor_left" class="crank"/>
        <geom name="crank_left" class="crank" fromto="0 0 0 -0.043 0 0" mass="0.15"/>
        <site name="crank_tip_left" pos="-0.043 0 0" size="0.006"/>
        <body name="rod_left" pos="-0.043 0 0">
          <joint name="rod_left_ball" class="rod"/>
          <geom name="rod_left" class="rod" fromto="0 0 0 0 0 -0.184" mass="0.06"/>
          <site name="rod_end_left" pos="0 0 -0.184" size="0.006"/>
        </body>
      </body>

      <body name="crank_right" pos="0.008 -0.030 0.124">
        <joint name="motor_right" class="crank"/>
        <geom name="crank_right" class="crank" fromto="0 0 0 -0.043 0 0" mass="0.15"/>
        <site name="crank_tip_right" pos="-0.043 0 0" size="0.006"/>
        <body name="rod_right" pos="-0.043 0 0">
          <joint name="rod_right_ball" class="rod"/>
          <geom name="rod_right" class="rod" fromto="0 0 0 0 0 -0.124" mass="0.06"/>
          <site name="rod_end_right" pos="0 0 -0.124" size="0.006"/>
        </body>
      </body>

      <body name="foot" pos="0 0 0">
        <joint name="ankle_pitch" type="hinge" axis="0 1 0" range="-0.87 0.52" damping="0.02"/>
        <joint name="ankle_roll" type="hinge" axis="1 0 0" range="-0.35 0.35" damping="0.02"/>
        <geom name="ankle_bracket" type="box" pos="-0.015 0 -0.02" size="0.03 0.04 0.02"
              mass="0.2" material="bracket"/>
        <geom name="sole" type="box" pos="0.035 0 -0.055" size="0.11 0.05 0.015" mass="0.8"
              material="foot"/>
        <!-- Looks only: a rubber tread under the sole and a marker on the toe (the renderer's
             tests find it in the picture where the exact kinematics put it). -->
        <geom name="tread" class="visual" type="box" pos="0.035 0 -0.0735" size="0.108 0.048 0.0035"
              material="tread"/>
        <geom name="toe_marker" class="visual" type="sphere" pos="0.125 0 -0.032" size="0.008"
              material="marker"/>
        <site name="foot_ball_left" pos="-0.035 0.030 0" size="0.006"/>
        <site name="foot_ball_right" pos="-0.035 -0.030 0" size="0.006"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <connect name="loop_left" class="loop" site1="rod_end_left" site2="foot_ball_left"/>
    <connect name="loop_right" class="loop" site1="rod_end_right" site2="foot_ball_right"/>
  </equality>

  <actuator>
    <motor name="motor_left" joint="motor_left" gear="1" ctrlrange="-45 45"/>
    <motor name="motor_right" joint="motor_right" gear="1" ctrlrange="-45 45"/>
  </actuator>

  <sensor>
    <!-- What a real robot measures: motor encoders. -->
    <jointpos name="motor_left_pos" joint="motor_left"/>
    <jointpos name="motor_right_pos" joint="motor_right"/>
    <jointvel name="motor_left_vel" joint="motor_left"/>
    <jointvel name="motor_right_vel" joint="motor_right"/>
    <!-- Ground truth for evaluation only: the passive joint angles. -->
    <jointpos name="ankle_pitch_pos" joint="ankle_pitch"/>
    <jointpos name="ankle_roll_pos" joint="ankle_roll"/>
    <jointvel name="ankle_pitch_vel" joint="ankle_pitch"/>
    <jointvel name="ankle_roll_vel" joint="ankle_roll"/>
  </sensor>
</mujoco>
