<!--
  The plane world of the 2-D study (the paper's "forward model regularizes the inverse
  model" simulation): a rectangle on a plane, free to translate and rotate (its planar
  joints, in objects/rectangle.xml), poked by a force applied at a point of it for a short
  time, and seen from straight above.

  No gravity and no contacts: the rectangle moves only under the pokes, and its joints'
  damping (the plane's friction) brings it to rest. The joints' ranges keep its centre
  inside the camera's view, as the arena's walls do.

  Geom groups: 0 the plane, 1 objects (added by poke_jax.sim.scene).
-->
<mujoco model="poke_plane">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.004" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>
  <visual>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <material name="plane" rgba="0.78 0.78 0.76 1" specular="0"/>
  </asset>

  <worldbody>
    <light name="top" directional="true" pos="0 0 1.5" dir="0 0 -1" diffuse="0.5 0.5 0.5"
           castshadow="false"/>
    <geom name="plane" type="plane" size="0.5 0.5 0.02" material="plane" contype="0"
          conaffinity="0" group="0"/>
    <!-- Straight down at the plane, which fills its view: 0.33 m either side of the centre. -->
    <camera name="top" pos="0 0 1.0" xyaxes="1 0 0 0 1 0" fovy="36.53"/>
  </worldbody>
</mujoco>
