// deferred geometry pass: the best pipeline's cancellation-free ray-sphere root (shaders/best/
// FragmentShader.frag), but it writes only reversed-Z depth and the atom's slot + 1. No lighting here:
// the shading pass lights each covered pixel once.
//
// VISIBILITY: the depth test runs before this shader (early_fragment_tests) against the PREPASS bound
// and writes nothing, so hidden fragments cost no shader work. The survivors are drawn twice: at
// Stage 0 each keeps the nearest depth per pixel with atomicMax on its bits (positive floats order as
// their bits do); at Stage 1 the fragment whose depth equals the kept one stores its slot + 1
// (atomicMax again, so a tie goes to the larger slot whatever the drawing order). Both stages are one
// program, so the depth is computed by the same code, bit for bit. PREPASS: no work at all.

uniform float Near;
uniform int ViewportWidth;
uniform int Stage;

in vec3 P;
in vec3 O;
flat in float R;
flat in uint SlotOut;

#if defined(PREPASS)
void main() {}
#else
#if defined(VISIBILITY)
layout(early_fragment_tests) in;
layout(std430, binding = 0) buffer Visibility { uint Nearest[]; };  // per pixel: slot + 1, depth bits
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
    int entry = 2 * (pixel.y * ViewportWidth + pixel.x);
    uint bits = floatBitsToUint(depth);
    if (Stage == 0) {
        atomicMax(Nearest[entry + 1], bits);
    } else if (bits == Nearest[entry + 1]) {
        atomicMax(Nearest[entry], SlotOut + 1u);
    }
#else
    SlotId = SlotOut + 1u;
    gl_FragDepth = depth;
#endif
}
#endif
