#version 330 core
// Hand-written baseline of examples/pbr.py's vertex stage, for docs/ports.md: LearnOpenGL's PBR
// lesson (src/6.pbr/1.1.lighting/1.1.pbr.vs) written again from its mathematics, as an engine
// programmer would. benchmarks/ports.py counts it with glslangValidator + spirv-opt -O.

layout(location = 0) in vec3 aPos;
layout(location = 1) in vec2 aTexCoords;
layout(location = 2) in vec3 aNormal;

uniform mat4 projection;
uniform mat4 view;
uniform mat4 model;

out vec2 TexCoords;
out vec3 WorldPos;
out vec3 Normal;

void main()
{
    WorldPos = vec3(model * vec4(aPos, 1.0));
    Normal = mat3(model) * aNormal;  // model has no shear: its 3x3 carries normals
    TexCoords = aTexCoords;
    gl_Position = projection * view * vec4(WorldPos, 1.0);
}
