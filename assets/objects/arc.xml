<!-- curved banana-like arc; novel object. Written by assets/generate_objects.py. -->
<mujoco model="arc">
  <compiler angle="degree"/>
  <asset>
    <material name="arc" rgba="0.95 0.9 0.5 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="arc">
      <geom type="box" size="0.02 0.014 0.018" name="arc_0" material="arc" mass="0.0625" condim="3" friction="0.5 0.005 0.0001" pos="-0.054833 -0.011487 0.018" euler="0 0 51.566"/>
      <geom type="box" size="0.02 0.014 0.018" name="arc_1" material="arc" mass="0.0625" condim="3" friction="0.5 0.005 0.0001" pos="-0.020686 0.011874 0.018" euler="0 0 17.189"/>
      <geom type="box" size="0.02 0.014 0.018" name="arc_2" material="arc" mass="0.0625" condim="3" friction="0.5 0.005 0.0001" pos="0.020686 0.011874 0.018" euler="0 0 -17.189"/>
      <geom type="box" size="0.02 0.014 0.018" name="arc_3" material="arc" mass="0.0625" condim="3" friction="0.5 0.005 0.0001" pos="0.054833 -0.011487 0.018" euler="0 0 -51.566"/>
    </body>
  </worldbody>
</mujoco>
