#version 450
// every_kind, scene default: GLSL 450 for Vulkan fragment shader, written by shadeonce

layout(location = 0) in vec4 coord;
layout(set = 0, binding = 2) uniform sampler2D flat_map;
layout(set = 0, binding = 3) uniform samplerCube sky_map;
layout(set = 0, binding = 4) uniform sampler3D volume_map;
layout(set = 0, binding = 5) uniform sampler2DArray layer_map;
layout(set = 0, binding = 6) uniform sampler2DShadow depth_map;
layout(location = 0) out vec4 color;

void main()
{
    color = (textureOffset(flat_map, coord.xy, ivec2(1, -1)) + texture(sky_map, coord.xyz * 2.0 - 1.0) + textureLod(volume_map, coord.xyz, coord.w) + textureGrad(layer_map, vec3(vec3(coord.xy, 1.0).xy, floor(vec3(coord.xy, 1.0).z + 0.5)), vec2(coord.w, 0.0), vec2(0.0, coord.w))) * texture(depth_map, coord.xyz);
}

// main: approximately 11 instruction slots used (5 texture, 6 arithmetic), 0 temporaries
