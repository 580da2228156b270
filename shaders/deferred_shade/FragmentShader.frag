// deferred shading pass: every covered pixel once. The geometry pass left the index + 1 of the atom
// it drew there (in this frame's stream of drawn atoms) and the hit's reversed-Z depth. The centre and
// the atom's index in the file come from the stream, colour and radius by that index; the hit is
// found again on the pixel's ray from small terms (exact at any distance, as the geometry pass's
// points find it), and the colour is the best pipeline's Blinn-Phong (same function, same constants).
// A hit inside its own atom (told by its depth) is the near-plane cap, lit facing the viewer as in
// `best`.
//
// EARLY_DEPTH (the benchmark's second floor): the target's depth already holds the G-buffer's, and
// the triangle lies at the far plane with the depth test on, so the background fails the test
// before the shader runs. Nothing here may then discard or write the depth (either turns an early
// test into a late one).

uniform usampler2D Ids;          // per pixel: index of the covering atom in the frame's stream + 1
uniform sampler2D Depth;
uniform usamplerBuffer Drawn;    // per drawn atom: eye-space centre (float bits), index in the file
uniform samplerBuffer Colors;    // per atom of the file
uniform samplerBuffer Radii;     // per atom of the file
uniform bool PerAtomRadius;
uniform float UniformRadius;
uniform float Near;
uniform bool Orthographic;  // parallel rays: the pixel's ray starts at (ndc * TanHalfFov, 0)
uniform vec2 TanHalfFov;    // perspective: tan of half the field of view; orthographic: half extents, A
uniform vec2 Viewport;
uniform vec3 LightDirection;
uniform float LightIntensity;
uniform vec3 CueColour;        // depth cueing: the colour blended toward (the background)
uniform vec3 CueRange;         // its start (distance from the eye along the view, Å), 1 / its length, its strength (0: off)

layout(location = 0) out vec4 FragColor;
layout(location = 1) out uint AtomId;

// `view`: the unit vector from the hit toward the viewer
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
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    uint id = texelFetch(Ids, pixel, 0).r;
    float depth = texelFetch(Depth, pixel, 0).r;
#ifndef EARLY_DEPTH
    if (id == 0u) {
        discard;
    }
#endif
    uvec4 atom = texelFetch(Drawn, int(id - 1u));
    vec3 c = uintBitsToFloat(atom.xyz);
    int k = int(atom.w);
    float r = PerAtomRadius ? texelFetch(Radii, k).r : UniformRadius;
    vec2 ndc = gl_FragCoord.xy / Viewport * 2.0 - 1.0;
    vec3 d = Orthographic ? vec3(0.0, 0.0, -1.0) : normalize(vec3(ndc * TanHalfFov, -1.0));
    float z = Near / depth;
    vec3 S = Orthographic ? vec3(ndc * TanHalfFov, -z) : d * (z / -d.z);
    vec3 normal = S - c;
    if (!Orthographic && abs(depth - 1.0) < 1e-6 && dot(normal, normal) <= r * r * 1.0001) {
        // the near-plane cap: best starts the ray on the near plane inside the atom, so its depth
        // is 1 there and the hit lies within the sphere (never in an orthographic view: its eye
        // lies behind every atom)
        normal = -d;
    } else {
        // the hit found again on the pixel's ray from small terms, as the geometry pass's points
        // find it: `perp` is the small vector from the centre to the ray's closest approach, and
        // the normal S - C = perp - sqrt(r^2 - |perp|^2) d is exact at any distance, where the hit
        // rebuilt from the depth is good only to a float's step of its distance (rings of shading
        // in a telephoto view). A pixel the rounding of the silhouette leaves outside keeps the
        // depth's hit.
        vec3 perp;
        if (Orthographic) {
            perp = vec3(ndc * TanHalfFov - c.xy, 0.0);
        } else {
            vec3 o = dot(c, d) * d - c;
            perp = o - dot(o, d) * d;
        }
        float delta = r * r - dot(perp, perp);
        if (delta >= 0.0) {
            normal = perp - sqrt(delta) * d;
            S = c + normal;
        }
    }
    vec3 view = Orthographic ? vec3(0.0, 0.0, 1.0) : normalize(-S);
    FragColor = vec4(cued(light(texelFetch(Colors, k).rgb, view, normal), -S.z), 1.0);
    AtomId = atom.w + 1u;
#ifndef EARLY_DEPTH
    gl_FragDepth = depth;
#endif
}
