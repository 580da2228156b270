// deferred geometry pass: the best pipeline's cancellation-free ray-sphere root (shaders/best/
// FragmentShader.frag), but it writes only reversed-Z depth and the drawn atom's index + 1. No lighting
// here: the shading pass lights each covered pixel once.
//
// Quads: the ray starts on the tangent-plane quad (P, interpolated) with O = P - C, small and exact.
// POINTS: the ray is the pixel's, rebuilt from gl_FragCoord, from the eye. For each atom of the
// cluster, `perp` is the small vector from the centre to the ray's point of closest approach, so the
// near hit lies sqrt(r^2 - |perp|^2) before that point: a root without cancellation, since |perp|^2
// comes from the small vector itself (what the quads' root gives when started a radius before the
// closest approach, with its terms that cancel left out). The hit's z is the centre's plus small
// terms. The nearest hit wins (the first atom on a tie, as if each were drawn on its own in order),
// and only its depth is divided out.

uniform float Near;
uniform bool Orthographic;  // parallel rays along -z, each from its pixel's point (PixelRay) on z = 0
uniform vec4 PixelRay;      // a pixel's ray at z = -1 (orthographic: its x, y): xy * gl_FragCoord.xy + zw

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
// The eye-space z of the pixel ray d's (unit) near hit on the sphere (C, R), or MISS: the one
// expression for single points and clusters alike, so that an atom's depth does not hang on whether
// it was drawn in a cluster (the compiler may fuse two forms' arithmetic differently). A point's
// atom lies wholly in front of the eye, so every hit is nearer than MISS.
const float MISS = -3.0e38;
float point_hit(vec3 C, float R, vec3 d) {
    if (Orthographic) {
        // the ray through the pixel's point q = d.xy along -z: its distance from the centre's line of
        // sight, and the near hit a root's height in front of the centre
        vec2 perp = d.xy - C.xy;
        float delta = R * R - dot(perp, perp);
        return delta < 0.0 ? MISS : C.z + sqrt(delta);
    }
    vec3 o = dot(C, d) * d - C;
    // o is off the perpendicular by the rounding of dot(C, d), a last bit of |C|: taking its own
    // projection out again, in small numbers, puts the hit back on the ray
    vec3 perp = o - dot(o, d) * d;
    float delta = R * R - dot(perp, perp);
    return delta < 0.0 ? MISS : C.z + (perp.z - sqrt(delta) * d.z);
}
#endif

void main() {
#ifdef POINTS
    // perspective: the pixel ray's direction; orthographic: the point it starts from, z = 0
    vec2 q = gl_FragCoord.xy * PixelRay.xy + PixelRay.zw;
    vec3 d = Orthographic ? vec3(q, 0.0) : normalize(vec3(q, -1.0));
#endif
#ifdef CLUSTER
    float nearest = MISS;  // z of the nearest hit so far
    uint which = 0u;
    for (uint k = 0u; k < Count; k++) {
        float hit = point_hit(Spheres[k].xyz, Spheres[k].w, d);
        if (hit > nearest) {
            nearest = hit;
            which = k;
        }
    }
    if (nearest == MISS) {
        discard;
    }
    DrawnId = Index + which + 1u;
    gl_FragDepth = Near / -nearest;
#elif defined(POINTS)
    float hit = point_hit(C, R, d);
    if (hit == MISS) {
        discard;
    }
    DrawnId = Index + 1u;
    gl_FragDepth = Near / -hit;
#else
    vec3 d = Orthographic ? vec3(0.0, 0.0, -1.0) : normalize(P);
    float t = near_hit(O, d, R);
    if (t < 0.0) {
        discard;
    }
    vec3 S = P + t * d;
    DrawnId = Index + 1u;
    gl_FragDepth = Near / -S.z;
#endif
}
