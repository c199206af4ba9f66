#version 330 core
// branches, scene plain: GLSL 330 core fragment shader, written by shadeonce

in vec2 quad_uv;
uniform float edge;
uniform sampler2D detail_map;  // texture unit 0
layout(location = 0) out vec4 color;

void main()
{
    vec4 so_sample_0 = texture(detail_map, quad_uv);
    vec3 tint;
    float so_cond_1;
    if (quad_uv.x > edge) {
        vec3 so_sub_1 = so_sample_0.xyz * 2.0 - 1.0;
        tint = so_sub_1 * inversesqrt(max(dot(so_sub_1, so_sub_1), 1.1754943508222875e-38)) * so_sample_0.w;
        so_cond_1 = so_sample_0.w + 0.5;
    } else {
        tint = so_sample_0.zyx * edge;
        so_cond_1 = so_sample_0.w * 2.0;
    }
    if (so_cond_1 < 0.6) {
        discard;
    }
    color = vec4(tint * so_cond_1, 1.0);
}

// main: approximately 16 instruction slots used (1 texture, 15 arithmetic), 4 temporaries
