<?xml version="1.0"?>
<!-- Image-based lighting: an envmap (EXR written by scripts/compare_mitsuba.py) over a
     rough plastic sphere and a conductor cube on a diffuse floor; gaussian filter. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="envmap" value="sky.exr"/>
    <default name="integrator" value="path"/>
    <integrator type="$integrator"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world"><lookat origin="0, -3, 1.2" target="0, 0, 0.3" up="0, 0, 1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="64"/><rfilter type="gaussian"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale x="2" y="2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="-0.4, 0, 0.4"/><float name="radius" value="0.4"/>
        <bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.6, 0.2, 0.2"/><float name="alpha" value="0.3"/></bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world"><scale value="0.3"/><translate x="0.6" z="0.3"/></transform>
        <bsdf type="roughconductor"><float name="alpha" value="0.2"/><string name="distribution" value="ggx"/></bsdf>
    </shape>
    <emitter type="envmap">
        <string name="filename" value="$envmap"/>
        <float name="scale" value="1.5"/>
        <transform name="to_world"><rotate x="1" angle="90"/></transform>
    </emitter>
</scene>
