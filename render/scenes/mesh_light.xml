<?xml version="1.0"?>
<!-- A mesh area light: Suzanne (data/meshes/suzanne.obj, 468 quads and 32 triangles,
     not watertight) emits on the side of its face normals, tilted toward a diffuse floor, beside
     the bunny mesh and an implicit sphere. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="128"/>
    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 1.6, 4.2" target="0, 0.6, 0" up="0, 1, 0"/>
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
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="../../data/meshes/suzanne.obj"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world"><rotate x="1" angle="60"/><scale value="0.5"/><translate x="-0.2" y="1.9" z="-0.3"/></transform>
        <emitter type="area"><rgb name="radiance" value="10, 8, 6"/></emitter>
    </shape>
    <shape type="obj">
        <string name="filename" value="../../data/meshes/bunny.obj"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world"><translate y="0.769"/><scale value="0.8"/><translate x="0.6"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.7, 0.7"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.9" y="0.35" z="0.2"/>
        <float name="radius" value="0.35"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.4, 0.7"/></bsdf>
    </shape>
</scene>
