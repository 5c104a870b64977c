<!-- tapered cup with a handle; train object. Written by assets/generate_objects.py. -->
<mujoco model="cup">
  <compiler angle="degree"/>
  <asset>
    <material name="cup" rgba="0.9 0.9 0.88 1" specular="0.3" shininess="0.3"/>
    <mesh name="cup_0" vertex="0.028 0 0 0.024249 0.014 0 0.014 0.024249 0 1.7145e-18 0.028 0 -0.014 0.024249 0 -0.024249 0.014 0 -0.028 3.429e-18 0 -0.024249 -0.014 0 -0.014 -0.024249 0 -5.1435e-18 -0.028 0 0.014 -0.024249 0 0.024249 -0.014 0 0.038 0 0.08 0.032909 0.019 0.08 0.019 0.032909 0.08 2.3268e-18 0.038 0.08 -0.019 0.032909 0.08 -0.032909 0.019 0.08 -0.038 4.6537e-18 0.08 -0.032909 -0.019 0.08 -0.019 -0.032909 0.08 -6.9805e-18 -0.038 0.08 0.019 -0.032909 0.08 0.032909 -0.019 0.08"/>
  </asset>
  <worldbody>
    <body name="cup">
      <geom type="mesh" mesh="cup_0" name="cup_0" material="cup" mass="0.11" condim="3" friction="0.6 0.005 0.0001" pos="0 0 0"/>
      <geom type="box" size="0.012 0.006 0.022" name="cup_1" material="cup" mass="0.11" condim="3" friction="0.6 0.005 0.0001" pos="0.046 0 0.045"/>
    </body>
  </worldbody>
</mujoco>
