<?xml version="1.0"?>
<!-- Smooth shading on a coarse mesh: Suzanne (data/meshes/suzanne.obj, 500 vertices with
     normals) filling the frame, direct light from a square light and a constant
     environment. `face_normals` (default false: the file's vertex normals) true shades
     with the facets. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>
    <default name="face_normals" value="false"/>
    <integrator type="path">
        <integer name="max_depth" value="2"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="-2.49, 1.6, 10.0" target="-2.49, 1.25, 4.1" up="0, 1, 0"/>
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
    <shape type="obj">
        <string name="filename" value="../../data/meshes/suzanne.obj"/>
        <boolean name="face_normals" value="$face_normals"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.55, 0.4"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="1.2"/><lookat origin="0.5, 5.5, 8.5" target="-2.49, 1.25, 4.1" up="0, 1, 0"/></transform>
        <emitter type="area"><rgb name="radiance" value="8"/></emitter>
    </shape>
    <emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>
</scene>
