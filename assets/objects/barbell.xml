<!-- bar with two square weights; train object. Written by assets/generate_objects.py. -->
<mujoco model="barbell">
  <compiler angle="degree"/>
  <asset>
    <material name="barbell" rgba="0.3 0.3 0.6 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="barbell">
      <geom type="capsule" size="0.01 0.05" name="barbell_0" material="barbell" mass="0.1333" condim="3" friction="0.5 0.005 0.0001" pos="0 0 0.025" zaxis="1 0 0"/>
      <geom type="box" size="0.014 0.03 0.025" name="barbell_1" material="barbell" mass="0.1333" condim="3" friction="0.5 0.005 0.0001" pos="-0.06 0 0.025"/>
      <geom type="box" size="0.014 0.03 0.025" name="barbell_2" material="barbell" mass="0.1333" condim="3" friction="0.5 0.005 0.0001" pos="0.06 0 0.025"/>
    </body>
  </worldbody>
</mujoco>
