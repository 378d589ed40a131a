<?xml version="1.0"?>
<!-- A reconstruction beside its reference: the optimizer's result.vol as an sdfgrid (left)
     and target.obj (right, in the same frame), both turned by $angle degrees about the
     vertical. examples/scripts/result_views.sh fills in the paths and the grid's placement
     (B-spline coefficient i of an N^3 result sits at (i + 0.5)/N of the grid's cube, so
     the file's [0,1]^3 is scaled by (N-1)/N and shifted by half a voxel). -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="width" value="256"/>
    <default name="height" value="128"/>
    <default name="result" value="result.vol"/>
    <default name="target" value="target.obj"/>
    <default name="grid_scale" value="1, 1, 1"/>
    <default name="grid_shift" value="-0.5, -0.5, -0.5"/>
    <default name="angle" value="0"/>
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 0.7, 2.8" target="0, -0.02, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="$width"/><integer name="height" value="$height"/></film>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="0.35"/></emitter>
    <emitter type="directional">
        <vector name="direction" value="-0.4, -1, -0.7"/>
        <rgb name="irradiance" value="2.2"/>
    </emitter>
    <shape type="sdfgrid">
        <string name="filename" value="$result"/>
        <string name="interpolation" value="cubic"/>
        <transform name="to_world">
            <scale value="$grid_scale"/>
            <translate value="$grid_shift"/>
            <rotate y="1" angle="$angle"/>
            <translate x="-0.6"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.6, 0.5"/></bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="$target"/>
        <transform name="to_world">
            <rotate y="1" angle="$angle"/>
            <translate x="0.6"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5, 0.6, 0.7"/></bsdf>
    </shape>
</scene>
