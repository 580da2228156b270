// best: eye-relative centres and the tangent-plane quad proxy (DESIGN.md §2).
//
// The CPU keeps atoms in spatial chunks (src/scene.rs). Each frame it computes, in f64, every chunk's
// origin relative to the eye and rotated into eye space (ChunkEye); each atom brings only its small f32
// offset from its chunk's origin. So the centre c below is exact to f32 relative to the eye, wherever
// the molecule sits in the world.
//
// Proxy: with d = |c|, n = c/d, the plane perpendicular to n through c - r n, touching the sphere at its
// point nearest the eye. The square of half-size h = r (d - r) / sqrt(d^2 - r^2) on that plane covers
// the sphere's silhouette cone seen from the eye, at any field angle, and the sphere lies wholly behind
// it. The offset O = P - c is formed from the small terms -r n + h (x u + y v), never by subtracting
// two large vectors, and handed to the fragment shader as its own varying.
//
// Orthographic (Orthographic true): every ray runs along -z, so the square of half-size r facing the
// viewer, through the sphere's nearest point, covers its silhouette exactly; HalfExtent is the half
// width and height of the view in A.
//
// Eye near or inside the atom (the quad would reach the near plane): a quad over the whole screen just
// beyond the near plane, from which the fragment shader casts the ray (a cap where the near plane cuts
// the atom). The build prepends one define of each group: PROXY_QUAD | PROXY_CUBE | PROXY_BILLBOARD,
// ROOTS_STABLE | ROOTS_EYE | ROOTS_PROXY, DEPTH_REVERSED (or none), NEAR_CAP (or none).

layout(location = 0) in vec3 Corner;  // template: quad corners (+-1, +-1, 0), or unit-cube corners (+-0.5)
layout(location = 1) in vec3 Color;   // couleurs_attribute
layout(location = 2) in vec3 Offset;  // atom centre minus its chunk's origin, world axes (A)
layout(location = 3) in float Radius; // sphere radius (A)
layout(location = 4) in uvec2 Index;  // (chunk index, atom index in the file's order)

uniform samplerBuffer ChunkEye; // per chunk: (origin - eye) in eye space, computed in f64
uniform mat3 ViewRotation;      // world directions -> eye directions
uniform mat4 Projection;        // eye -> clip
uniform float Near;             // near plane distance (A)
uniform vec2 TanHalfFov;        // tan of half the horizontal and vertical fields of view
uniform bool Orthographic;      // parallel rays along -z instead of rays from the eye
uniform vec2 HalfExtent;        // orthographic: half the width and height of the view (A)

out vec3 P;               // eye-space point on the proxy (the fragment's, interpolated)
out vec3 O;               // P - C, from small terms only
flat out vec3 C;          // eye-space sphere centre
flat out float R;         // radius
flat out vec3 FlatColor;
flat out uint AtomIndex;  // picking: atom index in the file's order

void main() {
    vec3 c = texelFetch(ChunkEye, int(Index.x)).xyz + ViewRotation * Offset;
    float r = Radius;
    C = c;
    R = r;
    FlatColor = Color;
    AtomIndex = Index.y;
    vec3 rel;
    bool degenerate = false;
#if defined(PROXY_CUBE)
    // the v2 proxy: a world-aligned cube of side 2r around the centre
    rel = ViewRotation * (Corner * (2.0 * r));
    degenerate = -(c.z + 1.7320508 * r) < Near;
#elif defined(PROXY_BILLBOARD)
    // control: an eye-facing square of half-size r in front of the centre (too small off-axis)
    rel = vec3(Corner.xy * r, r);
    degenerate = -(c.z + r) < Near;
#else
    if (Orthographic) {
        rel = vec3(Corner.xy * r, r);
        degenerate = -(c.z + r) < Near;
    } else {
        float d = length(c);
        vec3 n = c / d;
        vec3 helper = abs(n.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
        vec3 u = normalize(cross(helper, n));
        vec3 v = cross(n, u);
        float h = r * (d - r) / sqrt(d * d - r * r);
        rel = -r * n + h * (Corner.x * u + Corner.y * v);
        // the nearest corner of the quad (largest z) must stay beyond the near plane
        float nearest_z = c.z - r * n.z + h * (abs(u.z) + abs(v.z));
        degenerate = d - r < Near || -nearest_z < Near;
    }
#endif
    P = c + rel;
    O = rel;
    // An atom wholly nearer than the near plane, or wholly outside a side plane of the view volume,
    // draws nothing: its quad may reach the near plane (an atom beside or behind the eye), and the cap
    // below would otherwise turn it into a full-screen quad whose every fragment is discarded.
    vec2 side = Orthographic ? abs(c.xy) - HalfExtent
                             : (abs(c.xy) - TanHalfFov * -c.z) / sqrt(1.0 + TanHalfFov * TanHalfFov);
    if (c.z - r > -Near || side.x > r * 1.001 || side.y > r * 1.001) {
        gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
        return;
    }
#ifdef NEAR_CAP
    if (degenerate && Orthographic) {
        // the whole view, just beyond the near plane (which may lie behind the eye)
        P = vec3(Corner.xy * HalfExtent * 1.01, -(Near + 1e-3 * max(abs(Near), 1.0)));
        O = P - c;   // the cap is near the centre: small numbers
    } else if (degenerate) {
        // the quad just beyond the near plane, where clipping keeps it whole; its rays start on the
        // near plane itself (the quad's points scaled back along their rays to z = -Near), so that a
        // surface between the two planes is drawn, not cut away with the cap
        float z = Near * 1.001;
        vec3 quad = vec3(Corner.x * TanHalfFov.x * z * 1.01, Corner.y * TanHalfFov.y * z * 1.01, -z);
        gl_Position = Projection * vec4(quad, 1.0);
        P = quad / 1.001;
        O = P - c;   // c is near the eye here: small numbers, no cancellation
        return;
    }
#endif
    gl_Position = Projection * vec4(P, 1.0);
}
