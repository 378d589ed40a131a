<?xml version="1.0"?>
<!-- The reproductions' multi-view scene (y up): the optimized object (id "object", a
     placeholder sphere replaced by the optimizer's grid in the cube |x|,|y|,|z| < 0.5)
     stands on a diffuse floor (y = -0.5) under a 0.6 × 0.6 area light up and to the side,
     so that every view sees both the object's silhouette (primary term) and the shadow it
     casts on the floor (secondary term); a dim constant environment fills the shadows.
     Cameras come from the job's `view` lines. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="64"/>
    <default name="max_depth" value="2"/>
    <default name="integrator" value="path"/>
    <integrator type="$integrator">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.2, 2.2" target="0, -0.2, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="tent"/>
        </film>
    </sensor>
    <shape type="sphere" id="object">
        <point name="center" value="0, 0, 0"/>
        <float name="radius" value="0.3"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.6, 0.5"/></bsdf>
    </shape>
    <shape type="rectangle" id="floor">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="1.6"/><translate y="-0.5"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf>
    </shape>
    <shape type="rectangle" id="light">
        <transform name="to_world"><scale value="0.3"/><lookat origin="1.3, 1.7, 0.6" target="0, -0.3, 0" up="0, 1, 0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="30"/></emitter>
    </shape>
    <emitter type="constant" id="sky"><rgb name="radiance" value="0.25"/></emitter>
</scene>
