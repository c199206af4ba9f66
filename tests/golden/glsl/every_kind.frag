#version 330 core
// every_kind, scene default: GLSL 330 core fragment shader, written by shadeonce

in vec4 coord;
uniform sampler2D flat_map;  // texture unit 0
uniform samplerCube sky_map;  // texture unit 1
uniform sampler3D volume_map;  // texture unit 2
uniform sampler2DArray layer_map;  // texture unit 3
uniform sampler2DShadow depth_map;  // texture unit 4
layout(location = 0) out vec4 color;

void main()
{
    vec4 so_sample_0 = textureOffset(flat_map, coord.xy, ivec2(1, -1));
    vec4 so_add_1 = so_sample_0 + texture(sky_map, coord.xyz * 2.0 - 1.0);
    vec4 so_add_2 = so_add_1 + textureLod(volume_map, coord.xyz, coord.w);
    float so_sample_3 = texture(depth_map, coord.xyz);
    vec3 so_construct_4 = vec3(coord.xy, 1.0);
    vec2 so_construct_5 = vec2(coord.w, 0.0);
    vec2 so_construct_6 = vec2(0.0, coord.w);
    vec4 so_sample_grad_8 = textureGrad(layer_map, vec3(so_construct_4.xy, floor(so_construct_4.z + 0.5)), so_construct_5, so_construct_6);
    vec4 so_add_7 = so_add_2 + so_sample_grad_8;
    color = so_add_7 * so_sample_3;
}

// main: approximately 11 instruction slots used (5 texture, 6 arithmetic), 9 temporaries
