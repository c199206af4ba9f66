#version 330 core
// Hand-written baseline of examples/skinning.py's fragment stage, for docs/ports.md: the port's own
// lit stage (the original only samples its texture): the diffuse texture under one directional
// light, a fifth of it ambient. benchmarks/ports.py counts it with glslangValidator + spirv-opt -O.

in vec2 TexCoords;
in vec3 Normal;

uniform sampler2D texture_diffuse1;
uniform vec3 lightDir;  // toward the light, unit length

out vec4 FragColor;

void main()
{
    vec4 albedo = texture(texture_diffuse1, TexCoords);
    float lambert = max(dot(normalize(Normal), lightDir), 0.0);
    FragColor = vec4(albedo.rgb * (0.2 + 0.8 * lambert), albedo.a);
}
