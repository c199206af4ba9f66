#version 330 core
// assorted, scene plain: GLSL 330 core vertex shader, written by shadeonce

layout(location = 0) in vec2 corner;
uniform mat4 clip_from_quad;
out vec2 quad_uv;

void main()
{
    gl_Position = clip_from_quad * vec4(corner, vec2(0.0, 1.0));
    quad_uv = corner * 0.5 + 0.5;
}

// main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
