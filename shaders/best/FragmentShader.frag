// best: cancellation-free ray-sphere intersection (Haines et al., Ray Tracing Gems ch. 7), started on
// the proxy, and reversed-Z depth.
//
// d = normalize(P) is the unit ray from the eye; the ray starts at P, whose offset from the centre
// O = P - C arrives exact. With b = O.d, the squared distance from C to the ray's line is |O - b d|^2,
// so Delta = r^2 - |O - b d|^2 (no cancellation between two large numbers), q = -(b + s sqrt(Delta))
// with s = 1 if b >= 0 else -1 (GLSL sign(0) is 0, so not sign()), and the near root is
// t = min(c'/q, q) with c' = O.O - r^2. The hit is S = P + t d and the normal (S - C) = O + t d, again
// from small terms. A start inside the sphere (c' <= 0: the near plane cuts the atom) is the cap.
//
// Depth: reversed-Z (DEPTH_REVERSED): depth = Near / -S.z with an infinite far plane, cleared to 0 and
// tested GREATER in a 32-bit float buffer; otherwise the standard projection of S.
//
// Orthographic: the ray is d = -z from P (the same roots), the viewer is at +z for the light, and the
// depth is the projection's (reversed: linear, 1 at the near plane and 0 at the far one).

uniform mat4 Projection;
uniform float Near;
uniform vec3 LightDirection;  // eye space, pointing from the scene toward the light
uniform float LightIntensity; // 1.0 by default
uniform bool Orthographic;    // parallel rays along -z
uniform vec3 CueColour;        // depth cueing: the colour blended toward (the background)
uniform vec3 CueRange;         // its start (distance from the eye along the view, Å), 1 / its length, its strength (0: off)

in vec3 P;
in vec3 O;
flat in vec3 C;
flat in float R;
flat in vec3 FlatColor;
flat in uint AtomIndex;

layout(location = 0) out vec4 FragColor;
layout(location = 1) out uint AtomId;   // picking target: atom index + 1 (0 = background)

#if defined(ATOMCAST_GL4) && defined(DEPTH_REVERSED) && defined(ROOTS_STABLE)
layout(depth_less) out float gl_FragDepth;     // the hit lies behind the proxy: reversed depth only falls
#elif defined(ATOMCAST_GL4) && defined(ROOTS_STABLE)
layout(depth_greater) out float gl_FragDepth;
#endif

// Blinn-Phong with an ambient term, as v4; `view` points from the surface to the viewer.
vec3 light(vec3 colour, vec3 view, vec3 normal) {
    vec3 n = normalize(normal);
    vec3 l = normalize(LightDirection);
    vec3 h = normalize(l + view);
    float diffuse = max(dot(n, l), 0.0);
    float specular = diffuse > 0.0 ? pow(max(dot(n, h), 0.0), 48.0) : 0.0;
    float ambient = 0.25;
    return colour * (ambient + 0.75 * LightIntensity * diffuse) + vec3(0.35 * LightIntensity * specular);
}

// depth cueing (VMD's linear depth cue, PyMOL's fog): toward CueColour with the distance `z` from the
// eye along the view
vec3 cued(vec3 colour, float z) {
    float t = clamp((z - CueRange.x) * CueRange.y, 0.0, 1.0);
    return mix(colour, CueColour, CueRange.z * t);
}

void main() {
    vec3 d = Orthographic ? vec3(0.0, 0.0, -1.0) : normalize(P);
    float r2 = R * R;
    vec3 S;
    vec3 normal;
#if defined(ROOTS_EYE)
    // control: the textbook quadratic with the ray from the eye, t^2 - 2 (d.C) t + C.C - r^2 = 0
    float b = dot(d, C);
    float disc = b * b - (dot(C, C) - r2);
    if (disc < 0.0) {
        discard;
    }
    S = (b - sqrt(disc)) * d;
    normal = S - C;
#elif defined(ROOTS_PROXY)
    // control: v4's quadratic from the proxy point, with P - C formed here from two large vectors
    vec3 ac = P - C;
    float b = dot(d, ac);
    float disc = b * b - (dot(ac, ac) - r2);
    if (disc < 0.0) {
        discard;
    }
    S = P + (-b - sqrt(disc)) * d;
    normal = S - C;
#else
    float b = dot(O, d);
    vec3 perp = O - b * d;
    float delta = r2 - dot(perp, perp);
    if (delta < 0.0) {
        discard;
    }
    float c2 = dot(O, O) - r2;
    float t;
    if (c2 <= 0.0) {
        t = 0.0;          // the ray starts inside the atom: the near-plane cap, facing the viewer
        normal = -d;
    } else {
        float s = b >= 0.0 ? 1.0 : -1.0;
        float q = -(b + s * sqrt(delta));   // |q| >= sqrt(c2 + ...) > 0 here
        t = min(c2 / q, q);
        if (t < 0.0) {
            discard;      // both roots behind the start: the atom is behind the near plane
        }
        normal = O + t * d;
    }
    S = P + t * d;
#endif
    vec3 view = Orthographic ? vec3(0.0, 0.0, 1.0) : normalize(-S);
    FragColor = vec4(cued(light(FlatColor, view, normal), -S.z), 1.0);
    AtomId = AtomIndex + 1u;
#ifdef DEPTH_REVERSED
    gl_FragDepth = Orthographic ? (Projection * vec4(S, 1.0)).z : Near / -S.z;
#else
    vec4 clip = Projection * vec4(S, 1.0);
    float ndc_z = clip.z / clip.w;
    gl_FragDepth = 0.5 * (gl_DepthRange.diff * ndc_z + gl_DepthRange.near + gl_DepthRange.far);
#endif
}
