// deferred shading pass: every covered pixel once. The geometry pass left the atom's slot + 1 and the
// hit's reversed-Z depth; the hit is rebuilt on the pixel's ray at that depth (S.z = -Near / depth), the
// centre is fetched by slot, and the colour is the best pipeline's Blinn-Phong (same function, same
// constants). A hit inside its own atom is the near-plane cap, lit facing the viewer as in `best`.
// VISIBILITY: slot + 1 and the depth bits come from the visibility buffer instead (the two words of
// each entry), which this pass clears behind it for the next frame when ResetVisibility is set.

#ifdef VISIBILITY
layout(std430, binding = 0) buffer Visibility { uvec2 Nearest[]; };
uniform bool ResetVisibility;
#else
uniform usampler2D SlotIds;
uniform sampler2D Depth;
#endif
uniform samplerBuffer ChunkEye;
uniform samplerBuffer Offsets;
uniform usamplerBuffer ChunkOf;
uniform samplerBuffer Colors;
uniform usamplerBuffer Order;    // per slot: atom index in the file's order
uniform samplerBuffer Radii;
uniform bool PerAtomRadius;
uniform float UniformRadius;
uniform mat3 ViewRotation;
uniform float Near;
uniform vec2 TanHalfFov;
uniform vec2 Viewport;
uniform vec3 LightDirection;
uniform float LightIntensity;

layout(location = 0) out vec4 FragColor;
layout(location = 1) out uint AtomId;

vec3 light(vec3 colour, vec3 position, vec3 normal) {
    vec3 n = normalize(normal);
    vec3 l = normalize(LightDirection);
    vec3 view = normalize(-position);
    vec3 h = normalize(l + view);
    float diffuse = max(dot(n, l), 0.0);
    float specular = diffuse > 0.0 ? pow(max(dot(n, h), 0.0), 48.0) : 0.0;
    float ambient = 0.25;
    return colour * (ambient + 0.75 * LightIntensity * diffuse) + vec3(0.35 * LightIntensity * specular);
}

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
#ifdef VISIBILITY
    int entry = pixel.y * int(Viewport.x) + pixel.x;
    uvec2 nearest = Nearest[entry];
    if (ResetVisibility && nearest.x != 0u) {
        Nearest[entry] = uvec2(0u);
    }
    uint id = nearest.x;
    float depth = uintBitsToFloat(nearest.y);
#else
    uint id = texelFetch(SlotIds, pixel, 0).r;
    float depth = texelFetch(Depth, pixel, 0).r;
#endif
    if (id == 0u) {
        discard;
    }
    int k = int(id - 1u);
    vec3 c = texelFetch(ChunkEye, int(texelFetch(ChunkOf, k).r)).xyz + ViewRotation * texelFetch(Offsets, k).xyz;
    float r = PerAtomRadius ? texelFetch(Radii, k).r : UniformRadius;
    vec2 ndc = gl_FragCoord.xy / Viewport * 2.0 - 1.0;
    vec3 d = normalize(vec3(ndc * TanHalfFov, -1.0));
    float z = Near / depth;
    vec3 S = d * (z / -d.z);
    vec3 normal = S - c;
    // the near-plane cap: best starts the ray at z = -1.001 Near inside the atom, so its depth is
    // exactly 1 / 1.001 there and the hit lies within the sphere
    if (abs(depth - 1.0 / 1.001) < 1e-6 && dot(normal, normal) <= r * r * 1.0001) {
        normal = -d;
    }
    FragColor = vec4(light(texelFetch(Colors, k).rgb, S, normal), 1.0);
    AtomId = texelFetch(Order, k).r + 1u;
    gl_FragDepth = depth;
}
