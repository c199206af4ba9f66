#version 330 core
// builtins, scene no_preshade: GLSL 330 core vertex shader, written by shadeonce

layout(location = 0) in vec2 corner;
uniform mat4 clip_from_quad;
out vec3 wave;
out vec4 shear;

void main()
{
    gl_Position = clip_from_quad * vec4(corner, vec2(0.0, 1.0));
    wave = vec3(corner * 0.5, 0.25);
    shear = vec4(corner * 0.125, vec2(0.0625, -0.125));
}

// main: approximately 3 instruction slots used (0 texture, 3 arithmetic), 0 temporaries
