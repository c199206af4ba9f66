#version 330 core
// Hand-written baseline of examples/parallax_occlusion.py's fragment stage, for docs/ports.md:
// LearnOpenGL's parallax occlusion lesson (src/5.advanced_lighting/5.3.parallax_occlusion_mapping/
// 5.3.parallax_mapping.fs) written again from its mathematics, as an engine programmer would: march
// the view ray down through 8 to 32 depth layers until it is below the surface, interpolate between
// the last two layers, discard what left the texture, light with Blinn-Phong.
// benchmarks/ports.py counts it with glslangValidator + spirv-opt -O.

in vec3 FragPos;
in vec2 TexCoords;
in vec3 TangentLightPos;
in vec3 TangentViewPos;
in vec3 TangentFragPos;

uniform sampler2D diffuseMap;
uniform sampler2D normalMap;
uniform sampler2D depthMap;
uniform float heightScale;

out vec4 FragColor;

vec2 ParallaxMapping(vec2 texCoords, vec3 viewDir)
{
    const float minLayers = 8.0;
    const float maxLayers = 32.0;
    // a grazing view crosses more texels: more layers
    float numLayers = mix(maxLayers, minLayers, abs(dot(vec3(0.0, 0.0, 1.0), viewDir)));
    float layerDepth = 1.0 / numLayers;
    vec2 deltaTexCoords = viewDir.xy / viewDir.z * heightScale / numLayers;

    float layer = 0.0;
    vec2 coords = texCoords;
    float depth = texture(depthMap, coords).r;
    while (layer < depth) {
        coords -= deltaTexCoords;
        depth = texture(depthMap, coords).r;
        layer += layerDepth;
    }

    vec2 previous = coords + deltaTexCoords;
    float afterDepth = depth - layer;
    float beforeDepth = texture(depthMap, previous).r - layer + layerDepth;
    float weight = afterDepth / (afterDepth - beforeDepth);
    return previous * weight + coords * (1.0 - weight);
}

void main()
{
    vec3 viewDir = normalize(TangentViewPos - TangentFragPos);
    vec2 texCoords = ParallaxMapping(TexCoords, viewDir);
    if (texCoords.x > 1.0 || texCoords.y > 1.0 || texCoords.x < 0.0 || texCoords.y < 0.0)
        discard;

    vec3 normal = normalize(texture(normalMap, texCoords).rgb * 2.0 - 1.0);
    vec3 color = texture(diffuseMap, texCoords).rgb;
    vec3 lightDir = normalize(TangentLightPos - TangentFragPos);
    vec3 halfwayDir = normalize(lightDir + viewDir);

    vec3 ambient = 0.1 * color;
    vec3 diffuse = max(dot(lightDir, normal), 0.0) * color;
    vec3 specular = vec3(0.2) * pow(max(dot(normal, halfwayDir), 0.0), 32.0);
    FragColor = vec4(ambient + diffuse + specular, 1.0);
}
