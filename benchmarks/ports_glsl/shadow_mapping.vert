#version 330 core
// Hand-written baseline of examples/shadow_mapping.py's vertex stage, for docs/ports.md:
// LearnOpenGL's shadow mapping lesson (src/5.advanced_lighting/3.1.3.shadow_mapping/
// 3.1.3.shadow_mapping.vs) written again from its mathematics, as an engine programmer would. The
// lesson's VS_OUT block is written as its members, as the port has them.
// benchmarks/ports.py counts it with glslangValidator + spirv-opt -O.

layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec2 aTexCoords;

uniform mat4 projection;
uniform mat4 view;
uniform mat4 model;
uniform mat4 lightSpaceMatrix;

out vec3 FragPos;
out vec3 Normal;
out vec2 TexCoords;
out vec4 FragPosLightSpace;

void main()
{
    vec3 worldPos = vec3(model * vec4(aPos, 1.0));
    FragPos = worldPos;
    Normal = transpose(inverse(mat3(model))) * aNormal;
    TexCoords = aTexCoords;
    FragPosLightSpace = lightSpaceMatrix * vec4(worldPos, 1.0);
    gl_Position = projection * view * model * vec4(aPos, 1.0);
}
