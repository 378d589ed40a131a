<?xml version="1.0"?>
<!-- A scene for the camera's pose (y up): a flat-shaded chair mesh, a smooth-shaded
     Suzanne mesh and an implicit sphere on a floor, under an area light and a point
     light, in a dim constant environment. Moving the camera moves every silhouette, every
     crease and every shadow in view: `derivative camera_pose.xml` with the parameter camera:rotate:y
     runs all three terms, the primary over the meshes' edges and the sphere's
     silhouette, the secondary over the shadows the meshes and the sphere cast.
     suzanne_flat=true flat-shades Suzanne (camera_bench compares both). -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="64"/>
    <default name="max_depth" value="2"/>
    <default name="suzanne_flat" value="false"/>
    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="42"/>
        <transform name="to_world">
            <lookat origin="0.15, 0.85, 1.55" target="0, 0.2, 0" up="0, 1, 0"/>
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
    <shape type="obj" id="chair">
        <string name="filename" value="../../data/meshes/chair.obj"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world"><scale value="0.45"/><rotate y="1" angle="-30"/><translate x="-0.4" y="0.02" z="-0.3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.75, 0.35, 0.2"/></bsdf>
    </shape>
    <shape type="obj" id="suzanne">
        <string name="filename" value="../../data/meshes/suzanne.obj"/>
        <boolean name="face_normals" value="$suzanne_flat"/>
        <transform name="to_world"><translate x="2.49" y="-1.25" z="-4.1"/><scale value="0.13"/><rotate y="1" angle="-25"/><translate x="0.4" y="0.22" z="0.0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.45, 0.75"/></bsdf>
    </shape>
    <shape type="sphere" id="ball">
        <point name="center" value="0.05, 0.16, 0.55"/>
        <float name="radius" value="0.15"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7"/></bsdf>
    </shape>
    <shape type="rectangle" id="floor">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="1.5"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf>
    </shape>
    <shape type="rectangle" id="light">
        <transform name="to_world"><scale value="0.3"/><lookat origin="1.3, 1.9, 0.8" target="0, 0, 0" up="0, 1, 0"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="25"/></emitter>
    </shape>
    <emitter type="point" id="lamp">
        <point name="position" value="-1.0, 2.0, 1.2"/>
        <rgb name="intensity" value="3"/>
    </emitter>
    <emitter type="constant" id="sky"><rgb name="radiance" value="0.2"/></emitter>
</scene>
