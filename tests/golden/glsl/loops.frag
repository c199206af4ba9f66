#version 330 core
// loops, scene plain: GLSL 330 core fragment shader, written by shadeonce

in vec2 quad_uv;
uniform float edge;
uniform sampler2D detail_map;  // texture unit 0
layout(location = 0) out vec4 color;

void main()
{
    vec3 total = vec3(0.0, 0.0, 0.0);
    float scale = 1.0;
    for (int i = 0; i < 4; ++i) {
        total = total + textureLod(detail_map, quad_uv * scale, 0.0).xyz * scale;
        scale = scale * 0.5;
    }
    float depth = 0.0;
    float height = 1.0;
    while (depth < height) {
        float height_next = textureLod(detail_map, vec2(quad_uv.x + depth, quad_uv.y), 0.0).x * edge;
        depth = depth + 0.125;
        height = height_next;
    }
    color = vec4(total * 0.5, depth + height);
}

// main: approximately 14 instruction slots used (2 texture, 12 arithmetic), 5 temporaries
