<?xml version="1.0"?>
<!-- A sphere on a floor lit by a spot, a directional, a weak point and a small area light of very different powers (emitter selection by power), max depth 3. -->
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
    <emitter type="spot">
        <transform name="to_world">
            <lookat origin="0.6, -0.4, 1.8" target="0, 0.1, 0" up="0, 0, 1"/>
        </transform>
        <rgb name="intensity" value="6"/>
        <float name="cutoff_angle" value="35"/>
        <float name="beam_width" value="20"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="-0.3, 0.4, -1"/>
        <rgb name="irradiance" value="2"/>
    </emitter>
    <emitter type="point">
        <point name="position" value="-0.8, -0.6, 1.4"/>
        <rgb name="intensity" value="0.05"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="180"/>
            <scale x="0.2" y="0.2"/>
            <translate x="0.5" z="1.6"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="20"/></emitter>
    </shape>
</scene>
