#version 330 core
// Hand-written baseline of examples/shadow_mapping.py's fragment stage, for docs/ports.md:
// LearnOpenGL's shadow mapping lesson (src/5.advanced_lighting/3.1.3.shadow_mapping/
// 3.1.3.shadow_mapping.fs) written again from its mathematics, as an engine programmer would:
// Blinn-Phong, darkened by 3x3 percentage-closer filtering of the shadow map (which the host sets
// to nearest texels, clamped to a white border). benchmarks/ports.py counts it with
// glslangValidator + spirv-opt -O.

in vec3 FragPos;
in vec3 Normal;
in vec2 TexCoords;
in vec4 FragPosLightSpace;

uniform sampler2D diffuseTexture;
uniform sampler2D shadowMap;
uniform vec3 lightPos;
uniform vec3 viewPos;

out vec4 FragColor;

// the share of the 3x3 map texels around the fragment that lie nearer the light than it does
float ShadowCalculation(vec4 fragPosLightSpace, vec3 normal, vec3 lightDir)
{
    vec3 projCoords = fragPosLightSpace.xyz / fragPosLightSpace.w * 0.5 + 0.5;
    float currentDepth = projCoords.z;
    // more bias where the light grazes the surface, against shadow acne
    float bias = max(0.05 * (1.0 - dot(normal, lightDir)), 0.005);
    vec2 texelSize = 1.0 / vec2(textureSize(shadowMap, 0));

    float shadow = 0.0;
    for (int x = -1; x <= 1; ++x) {
        for (int y = -1; y <= 1; ++y) {
            float pcfDepth = texture(shadowMap, projCoords.xy + vec2(x, y) * texelSize).r;
            shadow += currentDepth - bias > pcfDepth ? 1.0 : 0.0;
        }
    }
    shadow /= 9.0;

    // past the light's far plane nothing is shadowed
    if (projCoords.z > 1.0)
        shadow = 0.0;
    return shadow;
}

void main()
{
    vec3 color = texture(diffuseTexture, TexCoords).rgb;
    vec3 normal = normalize(Normal);
    vec3 lightColor = vec3(0.3);
    vec3 lightDir = normalize(lightPos - FragPos);
    vec3 viewDir = normalize(viewPos - FragPos);
    vec3 halfwayDir = normalize(lightDir + viewDir);

    vec3 ambient = 0.3 * color;
    vec3 diffuse = max(dot(lightDir, normal), 0.0) * lightColor;
    vec3 specular = pow(max(dot(normal, halfwayDir), 0.0), 64.0) * lightColor;
    float shadow = ShadowCalculation(FragPosLightSpace, normal, lightDir);
    vec3 lighting = (ambient + (1.0 - shadow) * (diffuse + specular)) * color;
    FragColor = vec4(lighting, 1.0);
}
