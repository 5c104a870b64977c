<!-- three arms at 120 degrees (Y); novel object. Written by assets/generate_objects.py. -->
<mujoco model="tripod">
  <compiler angle="degree"/>
  <asset>
    <material name="tripod" rgba="0.5 0.8 0.9 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="tripod">
      <geom type="capsule" size="0.014 0.035" name="tripod_0" material="tripod" mass="0.08333" condim="3" friction="0.5 0.005 0.0001" pos="0.045 0 0.014" zaxis="1 0 0"/>
      <geom type="capsule" size="0.014 0.035" name="tripod_1" material="tripod" mass="0.08333" condim="3" friction="0.5 0.005 0.0001" pos="-0.022485 0.03898 0.014" zaxis="-0.49966 0.86622 0"/>
      <geom type="capsule" size="0.014 0.035" name="tripod_2" material="tripod" mass="0.08333" condim="3" friction="0.5 0.005 0.0001" pos="-0.022492 -0.038976 0.014" zaxis="-0.49982 -0.86613 0"/>
    </body>
  </worldbody>
</mujoco>
