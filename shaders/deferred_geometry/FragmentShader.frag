// deferred geometry pass: the best pipeline's cancellation-free ray-sphere root (shaders/best/
// FragmentShader.frag), but it writes only reversed-Z depth and the drawn atom's index + 1. No lighting
// here: the shading pass lights each covered pixel once.
//
// Quads: the ray starts on the tangent-plane quad (P, interpolated) with O = P - C, small and exact.
// POINTS: the ray is the pixel's, rebuilt from gl_FragCoord; for each atom of the cluster it starts a
// radius in front of its point of closest approach to the centre, so O is again small (|O| <= sqrt(2)
// r where it hits) and the same root applies; the nearest hit wins (the first atom on a tie, as if
// each were drawn on its own in order). The start lies outside the sphere, so c2 >= 0 and t is the
// near root.

uniform float Near;
uniform vec2 TanHalfFov;
uniform vec2 Viewport;

#ifdef CLUSTER
flat in vec4 Spheres[4];
flat in uint Count;
#else
flat in vec3 C;
flat in float R;
#endif
#ifndef POINTS
in vec3 P;
in vec3 O;
#endif
flat in uint Index;

layout(location = 0) out uint DrawnId;  // index in the frame's stream + 1 (0 = background)
#ifdef ATOMCAST_GL4
layout(depth_less) out float gl_FragDepth;
#endif

// The ray d from `start`, with o = start - centre: the distance to the sphere's near hit, or -1.
float near_hit(vec3 o, vec3 d, float r) {
    float r2 = r * r;
    float b = dot(o, d);
    vec3 perp = o - b * d;
    float delta = r2 - dot(perp, perp);
    if (delta < 0.0) {
        return -1.0;
    }
    float c2 = dot(o, o) - r2;
    float t = 0.0;
    if (c2 > 0.0) {
        float s = b >= 0.0 ? 1.0 : -1.0;
        float q = -(b + s * sqrt(delta));
        t = min(c2 / q, q);
    }
    return t;
}

#ifdef POINTS
// The reversed-Z depth of the pixel ray d's near hit on the sphere (C, R), or 0 where it misses:
// the one expression for single points and clusters alike, so that an atom's depth does not hang on
// whether it was drawn in a cluster (the compiler may fuse the two forms' arithmetic differently).
float point_depth(vec3 C, float R, vec3 d) {
    vec3 o = (dot(C, d) - R) * d - C;
    float t = near_hit(o, d, R);
    if (t < 0.0) {
        return 0.0;
    }
    vec3 S = C + o + t * d;
    return Near / -S.z;
}
#endif

void main() {
#ifdef POINTS
    vec2 ndc = gl_FragCoord.xy / Viewport * 2.0 - 1.0;
    vec3 d = normalize(vec3(ndc * TanHalfFov, -1.0));
#endif
#ifdef CLUSTER
    float best = 0.0;  // reversed-Z depth of the nearest hit so far (0: none)
    uint which = 0u;
    for (uint k = 0u; k < Count; k++) {
        float depth = point_depth(Spheres[k].xyz, Spheres[k].w, d);
        if (depth > best) {
            best = depth;
            which = k;
        }
    }
    if (best == 0.0) {
        discard;
    }
    DrawnId = Index + which + 1u;
    gl_FragDepth = best;
#elif defined(POINTS)
    float depth = point_depth(C, R, d);
    if (depth == 0.0) {
        discard;
    }
    DrawnId = Index + 1u;
    gl_FragDepth = depth;
#else
    vec3 d = normalize(P);
    float t = near_hit(O, d, R);
    if (t < 0.0) {
        discard;
    }
    vec3 S = P + t * d;
    DrawnId = Index + 1u;
    gl_FragDepth = Near / -S.z;
#endif
}
