// deferred geometry pass: the best pipeline's cancellation-free ray-sphere root (shaders/best/
// FragmentShader.frag), but it writes only reversed-Z depth and the atom's slot + 1. No lighting here:
// the shading pass lights each covered pixel once.
//
// VISIBILITY (when the context has 64-bit atomics): the depth test runs before this shader
// (early_fragment_tests) against the PREPASS bound and writes nothing, so hidden fragments cost no
// shader work; each survivor computes its true depth and keeps the nearest hit per pixel with one
// atomicMax of (depth bits << 32 | slot + 1) in the visibility buffer (positive floats order as their
// bits do; a tie goes to the larger slot, whatever the drawing order). PREPASS: no work at all.

uniform float Near;
uniform int ViewportWidth;

in vec3 P;
in vec3 O;
flat in float R;
flat in uint SlotOut;

#if defined(PREPASS)
void main() {}
#else
#if defined(VISIBILITY)
layout(early_fragment_tests) in;
layout(std430, binding = 0) buffer Visibility { uint64_t Nearest[]; };
#else
layout(location = 0) out uint SlotId;  // slot + 1 (0 = background)
#ifdef ATOMCAST_GL4
layout(depth_less) out float gl_FragDepth;
#endif
#endif

void main() {
    vec3 d = normalize(P);
    float r2 = R * R;
    float b = dot(O, d);
    vec3 perp = O - b * d;
    float delta = r2 - dot(perp, perp);
    if (delta < 0.0) {
        discard;
    }
    float c2 = dot(O, O) - r2;
    float t = 0.0;
    if (c2 > 0.0) {
        float s = b >= 0.0 ? 1.0 : -1.0;
        float q = -(b + s * sqrt(delta));
        t = min(c2 / q, q);
        if (t < 0.0) {
            discard;
        }
    }
    vec3 S = P + t * d;
    float depth = Near / -S.z;
#if defined(VISIBILITY)
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    uint64_t packed = (uint64_t(floatBitsToUint(depth)) << 32) | uint64_t(SlotOut + 1u);
    atomicMax(Nearest[pixel.y * ViewportWidth + pixel.x], packed);
#else
    SlotId = SlotOut + 1u;
    gl_FragDepth = depth;
#endif
}
#endif
