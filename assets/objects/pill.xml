<!-- capsule lying on its side; train object. Written by assets/generate_objects.py. -->
<mujoco model="pill">
  <compiler angle="degree"/>
  <asset>
    <material name="pill" rgba="0.2 0.75 0.3 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="pill">
      <geom type="capsule" size="0.024 0.04" name="pill_0" material="pill" mass="0.18" condim="6" friction="0.6 0.005 0.002" pos="0 0 0.024" zaxis="1 0 0"/>
    </body>
  </worldbody>
</mujoco>
