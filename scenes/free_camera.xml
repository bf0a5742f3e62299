<mujoco model="free_camera">
  <!-- vsdemo free camera: the same stereo head on an ideal 6-DOF mount and the same plate on a z/yaw object mount.
       World: z up, metres, radians. Generated once by hand-run arithmetic; this file is data. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <visual>
    <!-- The headlight moves with whichever camera renders. Matte materials (specular 0) and
         this headlight keep the white plate unsaturated (gray about 200) and the robot darker. -->
    <headlight ambient="0.22 0.22 0.22" diffuse="0.58 0.58 0.58" specular="0 0 0"/>
    <quality offsamples="4" numslices="64"/>
    <global offwidth="640" offheight="480"/>
    <map znear="0.01"/>
  </visual>
  <asset>
    <material name="plate" rgba="1 1 1 1" specular="0" shininess="0" reflectance="0"/>
    <material name="mark" rgba="0 0 0 1" specular="0" shininess="0" reflectance="0"/>
    <!-- the post glows a little so its grazing-lit flanks never look as dark as a mark -->
    <material name="post" rgba="0.85 0.85 0.85 1" emission="0.35" specular="0" shininess="0" reflectance="0"/>
    <material name="dark" rgba="0.25 0.26 0.28 1" specular="0" shininess="0" reflectance="0"/>
    <material name="black" rgba="0.05 0.05 0.05 1" specular="0" shininess="0" reflectance="0"/>
    <material name="link" rgba="0.42 0.44 0.48 1" specular="0" shininess="0" reflectance="0"/>
    <material name="floor" rgba="0.16 0.17 0.18 1" specular="0" shininess="0" reflectance="0"/>
  </asset>

  <worldbody>
    <body name="robot">
      <geom name="obj_pedestal" type="cylinder" pos="1.47 0 0.39" size="0.05 0.36" material="dark"/>
      <!-- Ideal camera mount (qpos 0:6): slides along world x, y, z, then hinges about z, y, x,
           all through the LEFT camera centre; q = 0 is the nominal pose (the left camera 1.0 m
           in front of the plate centre, optical axis along the plate normal). -->
      <body name="cam_mount_x" pos="0.37 0 0.51" gravcomp="1">
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
        <joint name="cam_x" type="slide" axis="1 0 0" range="-1.0 1.0"/>
        <body name="cam_mount_y" gravcomp="1">
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <joint name="cam_y" type="slide" axis="0 1 0" range="-1.0 1.0"/>
          <body name="cam_mount_z" gravcomp="1">
            <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
            <joint name="cam_z" type="slide" axis="0 0 1" range="-1.0 1.0"/>
            <body name="cam_mount_rz" gravcomp="1">
              <inertial pos="0 0 0" mass="0.3" diaginertia="0.001 0.001 0.001"/>
              <joint name="cam_rz" type="hinge" axis="0 0 1" range="-3.141592653589793 3.141592653589793"/>
              <body name="cam_mount_ry" gravcomp="1">
                <inertial pos="0 0 0" mass="0.3" diaginertia="0.001 0.001 0.001"/>
                <joint name="cam_ry" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
                <body name="cam_mount_rx" gravcomp="1">
                  <inertial pos="0 0 0" mass="0.3" diaginertia="0.001 0.001 0.001"/>
                  <joint name="cam_rx" type="hinge" axis="1 0 0" range="-3.141592653589793 3.141592653589793"/>
                  <!-- The same camera flange, bracket and head as in dual_arm.xml, with the
                       flange pose folded into each child: Pinocchio 4.1 misplaces sites in a
                       jointless body nested inside another jointless body. -->
                  <geom name="cam_flange" type="cylinder" pos="-0.0712718259663 -0.0643842125325 0.1" quat="0.999551110616 0 0 0.0299595939076" size="0.03 0.008" material="dark"/>
                  <!-- Stereo head on a bracket. Baseline 0.120 m, left camera at +y of the head; each camera
                       toed in by atan(0.06/1.0) so both optical axes cross 1.0 m ahead at camera height.
                       MuJoCo cameras look along -z with +y up; the *_cv sites sit at the same points in the
                       OpenCV convention (x right, y down, z forward): site_xmat = cam_xmat @ diag(1,-1,-1). -->
                  <geom name="cam_bracket" type="box" pos="-0.0413256806023 -0.0625874438107 0.055" quat="0.999551110616 0 0 0.0299595939076" size="0.008 0.02 0.045" material="dark"/>
                  <body name="cam_head" pos="-0.021361583693 -0.0613895979961 0" quat="0.999551110616 0 0 0.0299595939076" gravcomp="1">
                    <inertial pos="0 0 0" mass="1.2" diaginertia="0.003 0.0012 0.003"/>
                    <geom name="cam_head_box" type="box" size="0.02 0.09 0.022" material="dark"/>
                    <geom name="left_lens" type="cylinder" pos="0.013 0.06 0" quat="0.706789368459 0.0211846320137 0.706789368459 -0.0211846320137" size="0.012 0.01" material="black"/>
                    <geom name="right_lens" type="cylinder" pos="0.013 -0.06 0" quat="0.706789368459 -0.0211846320137 0.706789368459 0.0211846320137" size="0.012 0.01" material="black"/>
                    <camera name="left" pos="0.025 0.06 0" quat="-0.484795758354 -0.484795758354 0.514755352262 0.514755352262" fovy="26"/>
                    <camera name="right" pos="0.025 -0.06 0" quat="0.514755352262 0.514755352262 -0.484795758354 -0.484795758354" fovy="26"/>
                    <site name="left_cv" pos="0.025 0.06 0" quat="-0.484795758354 0.484795758354 -0.514755352262 0.514755352262" size="0.005" rgba="1 0 0 1" group="5"/>
                    <site name="right_cv" pos="0.025 -0.06 0" quat="0.514755352262 -0.514755352262 0.484795758354 -0.484795758354" size="0.005" rgba="0 0 1 1" group="5"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <!-- Object mount (qpos 6:8): the object flange of dual_arm.xml at its nominal pose, with
           obj_z (slide z, 0..0.15, nominal 0.01) and obj_r (hinge z, nominal 0). -->
      <body name="obj_mount" pos="1.47 0 0.6" quat="0 0 0 1" gravcomp="1">
        <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.01 0.001"/>
        <joint name="obj_z" type="slide" axis="0 0 1" range="0 0.15" armature="1.0"/>
        <geom name="obj_shaft" type="cylinder" pos="0 0 0.17" size="0.012 0.17" material="dark"/>
        <body name="obj_flange" gravcomp="1">
          <inertial pos="0 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
          <joint name="obj_r" type="hinge" axis="0 0 1" range="-3.14159265359 3.14159265359" armature="0.02"/>
          <geom name="obj_flange" type="cylinder" size="0.03 0.008" material="dark"/>
          <!-- Plate bracket, behind the plate (hidden from the cameras). -->
          <geom name="plate_rod" type="box" pos="0.02 0 -0.05" size="0.008 0.015 0.05" material="dark"/>
          <geom name="plate_arm" type="box" pos="0.055 0 -0.10" size="0.035 0.015 0.008" material="dark"/>
          <!-- The plate frame: at the nominal pose x = world -y, y = world +z, z = world -x (toward the
               camera). Its origin is the plate centre ON THE MARK PLANE: the front faces of the mark
               discs lie at plate z = 0; the white surface is 0.2 mm behind them (little proud, so the
               discs' black rims hardly show at an angle and do not bias the centroids). -->
          <body name="plate" pos="0.1 0 -0.1" quat="0.5 0.5 0.5 0.5" gravcomp="1">
            <inertial pos="0 0 -0.0027" mass="0.5" diaginertia="0.0028 0.0028 0.0056"/>
            <site name="plate" pos="0 0 0" size="0.004" rgba="0 1 0 1" group="5"/>
            <geom name="plate" type="box" pos="0 0 -0.0027" size="0.13 0.13 0.0025" material="plate"/>
            <!-- Marks: the front-face centre of each disc equals vsdemo.marks.plate_marks(n) and its
                 radius equals mark_radii(n) (computed once, written here). Disc centres are 0.15 mm
                 behind the face (0.3 mm thick). Triangle: group 3. Square (shared by the 5-mark plate): group 4.
                 Centre mark and its 60 mm post: group 5. -->
            <geom name="mark3_0" type="cylinder" pos="0.0692820323028 0 -0.00015" size="0.008 0.00015" material="mark" group="3"/>
            <geom name="mark3_1" type="cylinder" pos="-0.0346410161514 0.06 -0.00015" size="0.0115 0.00015" material="mark" group="3"/>
            <geom name="mark3_2" type="cylinder" pos="-0.0346410161514 -0.06 -0.00015" size="0.016 0.00015" material="mark" group="3"/>
            <geom name="mark4_0" type="cylinder" pos="0.06 0.06 -0.00015" size="0.007 0.00015" material="mark" group="4"/>
            <geom name="mark4_1" type="cylinder" pos="-0.06 0.06 -0.00015" size="0.0095 0.00015" material="mark" group="4"/>
            <geom name="mark4_2" type="cylinder" pos="-0.06 -0.06 -0.00015" size="0.0155 0.00015" material="mark" group="4"/>
            <geom name="mark4_3" type="cylinder" pos="0.06 -0.06 -0.00015" size="0.019 0.00015" material="mark" group="4"/>
            <geom name="mark5_4" type="cylinder" pos="0 0 0.05985" size="0.012 0.00015" material="mark" group="5"/>
            <geom name="mark5_post" type="cylinder" pos="0 0 0.02975" size="0.004 0.02995" material="post" group="5"/>
          </body>
        </body>
      </body>
    </body>
    <geom name="floor" type="plane" size="4 4 0.1" material="floor"/>
  </worldbody>
  <actuator>
    <position name="cam_x" joint="cam_x" kp="144000" kv="1440" ctrlrange="-1 1"/>
    <position name="cam_y" joint="cam_y" kp="124000" kv="1240" ctrlrange="-1 1"/>
    <position name="cam_z" joint="cam_z" kp="104000" kv="1040" ctrlrange="-1 1"/>
    <position name="cam_rz" joint="cam_rz" kp="442.8" kv="4.428" ctrlrange="-3.14159265359 3.14159265359"/>
    <position name="cam_ry" joint="cam_ry" kp="150.161" kv="1.50161" ctrlrange="-1.5 1.5"/>
    <position name="cam_rx" joint="cam_rx" kp="340.639" kv="3.40639" ctrlrange="-3.14159265359 3.14159265359"/>
    <position name="obj_z" joint="obj_z" kp="112000" kv="1120" ctrlrange="0 0.15"/>
    <position name="obj_r" joint="obj_r" kp="1113.35" kv="11.1335" ctrlrange="-3.14159265359 3.14159265359"/>
  </actuator>
  <keyframe>
    <key name="nominal" qpos="0 0 0 0 0 0 0.01 0" ctrl="0 0 0 0 0 0 0.01 0"/>
  </keyframe>
</mujoco>
