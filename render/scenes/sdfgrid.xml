<?xml version="1.0"?>
<!-- A trilinear sdfgrid (Mitsuba's own surface) read from a .vol file written by
     scripts/compare_mitsuba.py, on a floor under a rectangle light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="grid" value="torus.vol"/>
    <default name="interpolation" value="linear"/>
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, -2.2, 1.3" target="0, 0, 0.3" up="0, 0, 1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="64"/><rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale x="2" y="2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="sdfgrid">
        <string name="filename" value="$grid"/>
        <string name="interpolation" value="$interpolation"/>
        <transform name="to_world"><translate x="-0.5" y="-0.5" z="0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.6, 0.5"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="180"/><scale x="0.4" y="0.4"/><translate z="1.8"/></transform>
        <emitter type="area"><rgb name="radiance" value="9"/></emitter>
    </shape>
</scene>
