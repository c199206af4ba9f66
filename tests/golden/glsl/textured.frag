#version 330 core
// textured, scene plain: GLSL 330 core fragment shader, written by shadeonce

in vec2 quad_uv;
uniform vec4 tint;
uniform sampler2D base_map;  // texture unit 0
layout(location = 0) out vec4 color;

void main()
{
    color = texture(base_map, quad_uv) * tint;
}

// main: approximately 2 instruction slots used (1 texture, 1 arithmetic), 0 temporaries
