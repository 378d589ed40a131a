<?xml version="1.0"?>
<!-- Every BSDF, a disk light, a point light and a constant environment; y fov axis,
     tent filter. Renders identically (within noise) in Mitsuba 3 and isopath. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="integrator" value="path"/>
    <integrator type="$integrator">
        <integer name="max_depth" value="5"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="35"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="0.3, -3.2, 1.4" target="0, 0, 0.35" up="0, 0, 1"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="96"/>
            <integer name="height" value="64"/>
            <rfilter type="tent"/>
        </film>
    </sensor>
    <bsdf type="twosided" id="floor">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.55, 0.5, 0.45"/></bsdf>
    </bsdf>
    <shape type="rectangle">
        <transform name="to_world"><scale x="3" y="3"/></transform>
        <ref id="floor"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="90"/><scale x="3" y="1.5"/><translate y="1.5" z="1.5"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.5, 0.3"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="-0.75, 0, 0.35"/>
        <float name="radius" value="0.35"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.25"/>
            <rgb name="eta" value="0.2, 0.92, 1.1"/>
            <rgb name="k" value="3.9, 2.45, 2.14"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="0.05, 0.2, 0.35"/>
        <float name="radius" value="0.35"/>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <rgb name="diffuse_reflectance" value="0.1, 0.25, 0.7"/>
        </bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world"><scale value="0.25"/><rotate z="1" angle="30"/><translate x="0.85" y="-0.1" z="0.25"/></transform>
        <bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.7, 0.3, 0.1"/></bsdf>
    </shape>
    <shape type="disk">
        <transform name="to_world"><rotate x="1" angle="180"/><scale value="0.35"/><translate x="-0.3" y="-0.3" z="2.2"/></transform>
        <emitter type="area"><rgb name="radiance" value="14, 12, 10"/></emitter>
    </shape>
    <emitter type="point">
        <point name="position" value="1.2, -1.2, 1.5"/>
        <rgb name="intensity" value="1.5, 1.5, 2.0"/>
    </emitter>
    <emitter type="constant"><rgb name="radiance" value="0.08"/></emitter>
</scene>
