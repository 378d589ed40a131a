<?xml version="1.0"?>
<!-- A diffuse sphere on a floor under a spot light (cutoff 35°, beam 20°), max depth 3. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="96"/>
    <default name="integrator" value="path"/>
    <integrator type="$integrator">
        <integer name="max_depth" value="3"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, -2.2, 1.1" target="0, 0, 0.3" up="0, 0, 1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale x="2" y="2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="sphere" id="ball">
        <point name="center" value="0, 0, 0.3"/>
        <float name="radius" value="0.3"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.6, 0.5"/></bsdf>
    </shape>
    <emitter type="spot" id="spot">
        <transform name="to_world">
            <lookat origin="0.6, -0.4, 1.8" target="0, 0.1, 0" up="0, 0, 1"/>
        </transform>
        <rgb name="intensity" value="6"/>
        <float name="cutoff_angle" value="35"/>
        <float name="beam_width" value="20"/>
    </emitter>
</scene>
