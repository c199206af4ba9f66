#version 330 core
// Hand-written baseline of examples/parallax_occlusion.py's vertex stage, for docs/ports.md:
// LearnOpenGL's parallax occlusion lesson (src/5.advanced_lighting/5.3.parallax_occlusion_mapping/
// 5.3.parallax_mapping.vs) written again from its mathematics, as an engine programmer would. The
// lesson's VS_OUT block is written as its members, as the port has them.
// benchmarks/ports.py counts it with glslangValidator + spirv-opt -O.

layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec2 aTexCoords;
layout(location = 3) in vec3 aTangent;
layout(location = 4) in vec3 aBitangent;

uniform mat4 projection;
uniform mat4 view;
uniform mat4 model;
uniform vec3 lightPos;
uniform vec3 viewPos;

out vec3 FragPos;
out vec2 TexCoords;
out vec3 TangentLightPos;
out vec3 TangentViewPos;
out vec3 TangentFragPos;

void main()
{
    vec3 worldPos = vec3(model * vec4(aPos, 1.0));
    vec3 T = normalize(mat3(model) * aTangent);
    vec3 B = normalize(mat3(model) * aBitangent);
    vec3 N = normalize(mat3(model) * aNormal);
    mat3 toTangent = transpose(mat3(T, B, N));  // orthonormal: its transpose is its inverse

    FragPos = worldPos;
    TexCoords = aTexCoords;
    TangentLightPos = toTangent * lightPos;
    TangentViewPos = toTangent * viewPos;
    TangentFragPos = toTangent * worldPos;
    gl_Position = projection * view * model * vec4(aPos, 1.0);
}
