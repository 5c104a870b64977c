<!-- standing cone; novel object. Written by assets/generate_objects.py. -->
<mujoco model="cone">
  <compiler angle="degree"/>
  <asset>
    <material name="cone" rgba="0.85 0.3 0.1 1" specular="0.3" shininess="0.3"/>
    <mesh name="cone_0" vertex="0.045 0 0 0.040544 0.019525 0 0.028057 0.035182 0 0.010013 0.043872 0 -0.010013 0.043872 0 -0.028057 0.035182 0 -0.040544 0.019525 0 -0.045 5.5109e-18 0 -0.040544 -0.019525 0 -0.028057 -0.035182 0 -0.010013 -0.043872 0 0.010013 -0.043872 0 0.028057 -0.035182 0 0.040544 -0.019525 0 0 0 0.075"/>
  </asset>
  <worldbody>
    <body name="cone">
      <geom type="mesh" mesh="cone_0" name="cone_0" material="cone" mass="0.2" condim="3" friction="0.5 0.005 0.0001" pos="0 0 0"/>
    </body>
  </worldbody>
</mujoco>
