#version 330 core
// Hand-written baseline of examples/pbr.py's fragment stage, for docs/ports.md: LearnOpenGL's PBR
// lesson (src/6.pbr/1.1.lighting/1.1.pbr.fs) written again from its mathematics, as an engine
// programmer would: Cook-Torrance with GGX, Smith-Schlick and Schlick's Fresnel over four point
// lights, Reinhard and gamma 2.2. benchmarks/ports.py counts it with glslangValidator + spirv-opt -O.

in vec2 TexCoords;
in vec3 WorldPos;
in vec3 Normal;

uniform vec3 albedo;
uniform float metallic;
uniform float roughness;
uniform float ao;

uniform vec3 lightPositions[4];
uniform vec3 lightColors[4];
uniform vec3 camPos;

out vec4 FragColor;

const float PI = 3.14159265359;

// Trowbridge-Reitz: the share of microfacets facing H, alpha = roughness^2
float DistributionGGX(vec3 N, vec3 H, float roughness)
{
    float a = roughness * roughness;
    float a2 = a * a;
    float NdotH = max(dot(N, H), 0.0);
    float d = NdotH * NdotH * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// Schlick's fit of Smith's masking for GGX, k remapped for direct light
float GeometrySchlickGGX(float NdotV, float roughness)
{
    float r = roughness + 1.0;
    float k = r * r / 8.0;
    return NdotV / (NdotV * (1.0 - k) + k);
}

float GeometrySmith(vec3 N, vec3 V, vec3 L, float roughness)
{
    float view = GeometrySchlickGGX(max(dot(N, V), 0.0), roughness);
    float light = GeometrySchlickGGX(max(dot(N, L), 0.0), roughness);
    return light * view;
}

vec3 fresnelSchlick(float cosTheta, vec3 F0)
{
    return F0 + (1.0 - F0) * pow(clamp(1.0 - cosTheta, 0.0, 1.0), 5.0);
}

void main()
{
    vec3 N = normalize(Normal);
    vec3 V = normalize(camPos - WorldPos);
    // dielectrics reflect 4% at normal incidence, metals their albedo
    vec3 F0 = mix(vec3(0.04), albedo, metallic);

    vec3 Lo = vec3(0.0);
    for (int i = 0; i < 4; ++i) {
        vec3 toLight = lightPositions[i] - WorldPos;
        vec3 L = normalize(toLight);
        vec3 H = normalize(V + L);
        float dist = length(toLight);
        float attenuation = 1.0 / (dist * dist);
        vec3 radiance = lightColors[i] * attenuation;

        float NDF = DistributionGGX(N, H, roughness);
        float G = GeometrySmith(N, V, L, roughness);
        vec3 F = fresnelSchlick(clamp(dot(H, V), 0.0, 1.0), F0);
        float NdotL = max(dot(N, L), 0.0);
        // the small term keeps a grazing light or view from dividing by zero
        vec3 specular = NDF * G * F / (4.0 * max(dot(N, V), 0.0) * NdotL + 0.0001);
        // what Fresnel does not reflect is diffused, by non-metals only
        vec3 kD = (vec3(1.0) - F) * (1.0 - metallic);
        Lo += (kD * albedo / PI + specular) * radiance * NdotL;
    }

    vec3 color = vec3(0.03) * albedo * ao + Lo;
    color = color / (color + vec3(1.0));
    color = pow(color, vec3(1.0 / 2.2));
    FragColor = vec4(color, 1.0);
}
