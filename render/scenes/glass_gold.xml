<?xml version="1.0"?>
<!-- A glass sphere (dielectric), a gold sphere (conductor material="Au"), a rough glass
     sphere (roughdielectric, GGX) and a rough copper sphere (roughconductor "Cu") on a
     checkerboard floor lit by a rectangle light. Compared with Mitsuba 3 by
     render/scripts/compare_materials.py. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="integrator" value="path"/>
    <integrator type="$integrator">
        <integer name="max_depth" value="8"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="38"/>
        <transform name="to_world">
            <lookat origin="0, -3.4, 1.6" target="0, 0, 0.3" up="0, 0, 1"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="80"/>
            <integer name="height" value="60"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale x="2.5" y="2.5"/></transform>
        <bsdf type="diffuse">
            <texture name="reflectance" type="checkerboard">
                <rgb name="color0" value="0.8, 0.75, 0.7"/>
                <rgb name="color1" value="0.1, 0.15, 0.3"/>
                <transform name="to_uv"><scale x="6" y="6"/></transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="-0.55, 0, 0.4"/>
        <float name="radius" value="0.4"/>
        <bsdf type="dielectric">
            <string name="int_ior" value="bk7"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="0.5, 0.3, 0.4"/>
        <float name="radius" value="0.4"/>
        <bsdf type="conductor"><string name="material" value="Au"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="0.15, -0.75, 0.22"/>
        <float name="radius" value="0.22"/>
        <bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
            <float name="int_ior" value="1.33"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="-1.1, -0.8, 0.2"/>
        <float name="radius" value="0.2"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.2"/>
            <string name="material" value="Cu"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="180"/><scale x="0.6" y="0.4"/><translate x="0.3" y="-0.4" z="2.4"/></transform>
        <emitter type="area"><rgb name="radiance" value="18, 17, 15"/></emitter>
    </shape>
</scene>
