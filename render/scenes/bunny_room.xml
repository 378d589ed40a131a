<?xml version="1.0"?>
<!-- A triangle-mesh scene: the Stanford bunny (data/meshes/bunny.obj, y up, 6598
     triangles) on the floor of an open room (floor, back and side walls), lit by a
     square light under the ceiling. `mesh`/`meshtype` select another mesh file (the
     mesh benchmark passes a subdivided bunny); `face_normals` (default true: the
     geometric normal) false shades with the interpolated vertex normals. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="128"/>
    <default name="mesh" value="../../data/meshes/bunny.obj"/>
    <default name="face_normals" value="true"/>
    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 0.9, 3.2" target="0, 0.55, 0" up="0, 1, 0"/>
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
    <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.6"/></bsdf>
    <shape type="obj" id="bunny">
        <string name="filename" value="$mesh"/>
        <boolean name="face_normals" value="$face_normals"/>
        <transform name="to_world">
            <translate y="0.769"/>
            <scale value="0.9"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.55, 0.4"/></bsdf>
    </shape>
    <!-- floor (y = 0), back wall (z = -1.5), left (red) and right (green) walls -->
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="1.5"/></transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="1.5"/><translate y="1.5" z="-1.5"/></transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate y="1" angle="90"/><scale value="1.5"/><translate x="-1.5" y="1.5"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.15, 0.1"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate y="1" angle="-90"/><scale value="1.5"/><translate x="1.5" y="1.5"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.15, 0.5, 0.15"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="90"/><scale value="0.5"/><translate y="2.4"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="10"/></emitter>
    </shape>
</scene>
