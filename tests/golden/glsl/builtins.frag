#version 330 core
// builtins, scene no_preshade: GLSL 330 core fragment shader, written by shadeonce

in vec3 wave;
in vec4 shear;
uniform float period;
uniform vec3 spread;
uniform mat4 frame;
uniform mat4 tilt;
layout(location = 0) out vec4 color;

void main()
{
    vec3 so_mul_0 = spread * wave;
    mat4 so_columns_1 = mat4(vec4(1.0, shear.x, 0.0, shear.y), vec4(shear.z, 1.0, shear.w, 0.0), vec4(0.0, shear.y, 1.0, shear.x), vec4(shear.w, 0.0, shear.z, 1.0));
    mat3 so_columns_2 = mat3(vec3(1.0, shear.xy), vec3(shear.z, vec2(1.0, 0.0)), vec3(shear.w, vec2(0.0, 1.0)));
    color = vec4(exp(wave) + log(wave * wave + 0.5) + tan(wave * 1.2) * 0.25 + (mod(so_mul_0 * 5.0, vec3(period)) + mod(spread, vec3(-period)) * 0.125) * 0.5 + (wave * spread + vec3(0.5, -0.25, 1.0)) * 0.125 + (trunc(so_mul_0) + roundEven(spread * 1.3) - ceil(so_mul_0 * 0.7)) * 0.0625 + ((inverse(so_columns_1 * frame) * vec4(wave, 1.0)).xyz * 0.25 + ((mat3(tilt) * wave) + (transpose(mat3(frame)) * wave)) * 0.125 + ((inverse(so_columns_2) * wave) * determinant(so_columns_2) + determinant(so_columns_1) * 0.5) + ((outerProduct(wave, vec3(0.5, 1.0, -1.0)) * wave) + (outerProduct(shear, vec4(wave, 1.0)) * shear).xyz) + ((frame * tilt) * vec4(wave, 1.0)).xyz * 0.125) + (asin(wave * 0.9) + acos(wave.zxy * 0.8) * 0.5 + atan(wave * 3.0) + atan(wave.yzx, wave + 1.5)) * 0.25, dot(wave, wave));
}

// main: approximately 78 instruction slots used (0 texture, 78 arithmetic), 3 temporaries
