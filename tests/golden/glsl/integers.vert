#version 330 core
// integers, scene default: GLSL 330 core vertex shader, written by shadeonce

layout(location = 0) in vec2 corner;
out vec2 quad_uv;

void main()
{
    gl_Position = vec4(corner, vec2(0.0, 1.0));
    quad_uv = corner * 0.5 + 0.5;
}

// main: approximately 2 instruction slots used (0 texture, 2 arithmetic), 0 temporaries
