#version 330 core
// nested, scene plain: GLSL 330 core fragment shader, written by shadeonce

in vec2 quad_uv;
uniform float edge;
uniform sampler2D detail_map;  // texture unit 0
layout(location = 0) out vec4 color;

vec3 smear(vec2 coord)
{
    vec3 total = vec3(0.0, 0.0, 0.0);
    float scale = 1.0;
    for (int i = 0; i < 3; ++i) {
        vec4 so_sample_lod_0 = textureLod(detail_map, coord * scale, 0.0);
        vec3 so_cond_0;
        if (so_sample_lod_0.x > edge) {
            so_cond_0 = total + so_sample_lod_0.xyz;
        } else {
            so_cond_0 = total * 0.5;
        }
        total = so_cond_0;
        scale = scale * 1.5;
    }
    return total;
}

void main()
{
    float depth = 0.0;
    while (true) {
        float probe = textureLod(detail_map, quad_uv + vec2(depth, depth), 0.0).y * 2.0;
        if (!(probe > depth + edge)) {
            break;
        }
        depth = depth + 0.25;
    }
    color = vec4(smear(quad_uv) + smear(quad_uv.yx), depth);
}

// main: approximately 18 instruction slots used (2 texture, 16 arithmetic), 6 temporaries
