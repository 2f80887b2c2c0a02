<!-- The Mitsuba subset in one small scene, the seed of tests/stress.rs's XML fuzzing:
     defaults and $substitution, a perspective sensor with lookat, every shape, BSDF,
     texture and emitter kind the importer reads, and references. -->
<scene version="3.0.0">
	<default name="spp" value="16" />
	<default name="res" value="24" />
	<integrator type="path">
		<integer name="max_depth" value="8" />
	</integrator>
	<sensor type="perspective">
		<float name="fov" value="45" />
		<string name="fov_axis" value="y" />
		<transform name="to_world">
			<lookat origin="0, 1, 4" target="0, 0.5, 0" up="0, 1, 0" />
		</transform>
		<sampler type="independent">
			<integer name="sample_count" value="$spp" />
		</sampler>
		<film type="hdrfilm">
			<integer name="width" value="$res" />
			<integer name="height" value="$res" />
			<rfilter type="gaussian" />
		</film>
	</sensor>
	<texture type="checkerboard" id="checks">
		<rgb name="color0" value="0.8, 0.8, 0.8" />
		<rgb name="color1" value="0.2 0.2 0.2" />
		<transform name="to_uv">
			<scale x="4" y="4" />
		</transform>
	</texture>
	<bsdf type="twosided" id="floor">
		<bsdf type="diffuse">
			<ref name="reflectance" id="checks" />
		</bsdf>
	</bsdf>
	<bsdf type="roughconductor" id="gold">
		<string name="material" value="Au" />
		<string name="distribution" value="ggx" />
		<float name="alpha" value="0.1" />
	</bsdf>
	<bsdf type="conductor" id="mirror">
		<rgb name="eta" value="0.2, 0.9, 1.1" />
		<rgb name="k" value="3.9, 2.4, 2.2" />
		<float name="ext_eta" value="1.0" />
	</bsdf>
	<bsdf type="roughdielectric" id="frosted">
		<float name="int_ior" value="1.5" />
		<string name="ext_ior" value="air" />
		<float name="alpha_u" value="0.05" />
		<float name="alpha_v" value="0.3" />
	</bsdf>
	<bsdf type="dielectric" id="glass">
		<string name="int_ior" value="bk7" />
	</bsdf>
	<shape type="rectangle">
		<transform name="to_world">
			<rotate x="1" angle="-90" />
			<scale value="3" />
		</transform>
		<ref id="floor" />
	</shape>
	<shape type="sphere">
		<point name="center" x="-0.8" y="0.5" z="0" />
		<float name="radius" value="0.5" />
		<ref id="gold" />
	</shape>
	<shape type="cube">
		<transform name="to_world">
			<scale value="0.3" />
			<translate x="0.8" y="0.3" z="0" />
		</transform>
		<ref id="glass" />
	</shape>
	<shape type="obj">
		<string name="filename" value="cube.obj" />
		<boolean name="face_normals" value="true" />
		<boolean name="flip_normals" value="false" />
		<transform name="to_world">
			<matrix value="0.2 0 0 0 0 0.2 0 1.2 0 0 0.2 -0.5 0 0 0 1" />
		</transform>
		<ref id="frosted" />
	</shape>
	<shape type="disk">
		<transform name="to_world">
			<translate x="0" y="0.01" z="1" />
		</transform>
		<ref id="mirror" />
	</shape>
	<shape type="rectangle">
		<boolean name="flip_normals" value="true" />
		<transform name="to_world">
			<rotate x="1" angle="-90" />
			<scale value="0.5" />
			<translate y="2.5" />
		</transform>
		<bsdf type="diffuse">
			<rgb name="reflectance" value="0" />
		</bsdf>
		<emitter type="area">
			<rgb name="radiance" value="10, 9, 8" />
		</emitter>
	</shape>
	<emitter type="point">
		<point name="position" value="1, 2, 1" />
		<rgb name="intensity" value="2" />
	</emitter>
	<emitter type="constant">
		<rgb name="radiance" value="0.05" />
	</emitter>
</scene>
