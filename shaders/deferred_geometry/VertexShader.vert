// deferred geometry pass: one atom per vertex (POINTS) or per instance (quads). The CPU sends only the
// atoms that survived culling, each as its centre in eye space (computed in f64, rounded once) and its
// index in the file; the radius comes from a buffer texture by that index.
//
// POINTS (small atoms on screen): one point draws one atom, or with CLUSTER a cluster of 2 to 4
// atoms that follow each other in the stream (neighbours in space: the stream is in chunk order),
// read from the stream's buffer texture. The point's square covers the pixel rectangle Clip that the
// CPU computed: the union of the atoms' rectangles, each the pixels whose centres lie inside the
// sphere's exact screen rectangle (per axis, the planes through the eye tangent to the sphere have
// slopes (c z +- r sqrt(c^2 + z^2 - r^2)) / (z^2 - r^2), z the centre's distance in front of the
// eye), or, where the depth drawn so far hides the rest of an atom, only the pixels that could still
// show it. The point sits at the depth of the nearest point of its spheres (so the shader's depth is
// never nearer: depth_less). On llvmpipe a point costs ~0.3 us before its first fragment, so atoms of
// 3 px cost less drawn four to a point.
// Quads: the best pipeline's tangent-plane quad (shaders/best/VertexShader.vert); in an orthographic
// view (Orthographic), the sphere's own square facing the viewer, at its front, whose corners the
// rays run through along -z: x and y map to the screen by the view's half extents (TanHalfFov holds
// them), and the depth is the fragment shader's.

#ifdef POINTS
layout(location = 0) in uvec4 Clip;    // pixels [x0, x1) x [y0, y1) the point must cover
layout(location = 1) in uvec2 Members;  // first atom in the stream, count (1 to 4)
uniform usamplerBuffer Drawn;           // the stream: eye-space centre (float bits), index in the file
#else
layout(location = 0) in vec3 Centre;  // eye space, A
layout(location = 1) in uint Atom;
#endif

uniform samplerBuffer Radii;  // per atom of the file: radius (A), when PerAtomRadius
uniform bool PerAtomRadius;
uniform float UniformRadius;
uniform mat4 Projection;
uniform float Near;
uniform bool Orthographic;
uniform vec2 TanHalfFov;  // perspective: tan of half the field of view; orthographic: half extents, A
uniform vec2 Viewport;
uniform int BaseIndex;  // quads: index of this draw's first atom in the frame's stream

#ifdef CLUSTER
flat out vec4 Spheres[4];  // eye-space centre and radius of each atom of the cluster
flat out uint Count;
#else
flat out vec3 C;
flat out float R;
#endif
#ifndef POINTS
out vec3 P;
out vec3 O;
#endif
flat out uint Index;  // stream index (of the cluster's first atom)

float radius_of(uint atom) {
    return PerAtomRadius ? texelFetch(Radii, int(atom)).r : UniformRadius;
}

void main() {
#ifdef POINTS
    Index = Members.x;
    float nearest = 0.0;
#ifdef CLUSTER
    Count = Members.y;
    for (uint k = 0u; k < 4u; k++) {
        Spheres[k] = vec4(0.0, 0.0, 1.0, 0.0);
        if (k < Count) {
            uvec4 a = texelFetch(Drawn, int(Index + k));
            vec3 c = uintBitsToFloat(a.xyz);
            float r = radius_of(a.w);
            Spheres[k] = vec4(c, r);
            nearest = max(nearest, Near / (-c.z - r));
        }
    }
#else
    uvec4 a = texelFetch(Drawn, int(Index));
    C = uintBitsToFloat(a.xyz);
    R = radius_of(a.w);
    nearest = Near / (-C.z - R);
#endif
    // a square of side max(width, height) centred on the rectangle covers each of its pixel centres
    vec2 lo = vec2(Clip.xz);
    vec2 hi = vec2(Clip.yw);
    gl_PointSize = max(hi.x - lo.x, hi.y - lo.y);
    gl_Position = vec4((lo + hi) / Viewport - 1.0, nearest, 1.0);
#else
    vec3 c = Centre;
    float r = radius_of(Atom);
    C = c;
    R = r;
    Index = uint(BaseIndex + gl_InstanceID);
    vec2 corner = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1)) * 2.0 - 1.0;
    if (Orthographic) {
        vec2 off_side = abs(c.xy) - TanHalfFov;
        if (c.z - r > -Near || off_side.x > r * 1.001 || off_side.y > r * 1.001) {
            gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
            return;
        }
        O = vec3(corner * r, r);
        P = c + O;
        gl_Position = vec4(P.xy / TanHalfFov, 0.5, 1.0);
        return;
    }
    float d = length(c);
    vec3 n = c / d;
    vec3 helper = abs(n.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 u = normalize(cross(helper, n));
    vec3 v = cross(n, u);
    float h = r * (d - r) / sqrt(d * d - r * r);
    vec3 rel = -r * n + h * (corner.x * u + corner.y * v);
    float nearest_z = c.z - r * n.z + h * (abs(u.z) + abs(v.z));
    bool degenerate = d - r < Near || -nearest_z < Near;
    P = c + rel;
    O = rel;
    // an atom wholly behind the near plane, or wholly outside a side plane of the view volume,
    // draws nothing (best's shader would draw it as a full-screen quad that its fragments discard)
    vec2 side = (abs(c.xy) - TanHalfFov * -c.z) / sqrt(1.0 + TanHalfFov * TanHalfFov);
    if (c.z - r > -Near || side.x > r * 1.001 || side.y > r * 1.001) {
        gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
        return;
    }
    if (degenerate) {
        // as best's: the quad just beyond the near plane, its rays started on the plane itself
        float zn = Near * 1.001;
        vec3 quad = vec3(corner.x * TanHalfFov.x * zn * 1.01, corner.y * TanHalfFov.y * zn * 1.01, -zn);
        gl_Position = Projection * vec4(quad, 1.0);
        P = quad / 1.001;
        O = P - c;
        return;
    }
    gl_Position = Projection * vec4(P, 1.0);
#endif
}
