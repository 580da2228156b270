// deferred geometry pass: the best pipeline's tangent-plane quad (shaders/best/VertexShader.vert), fed
// by vertex pulling. Each instance is one atom *slot* (its index in chunk order); the slots of the
// chunks that survive culling are streamed per frame in front-to-back order, and the atom's offset,
// chunk and radius are fetched from buffer textures that change only when the frame does.
//
// PREPASS (the visibility path's first pass): instead of the tangent quad, the square inscribed in the
// sphere's central disc, in the plane through the centre facing the eye (half-size 0.7 r < r/sqrt 2).
// Every ray through that square meets the sphere in front of the plane, so the square's own depth,
// written with no fragment shader work and llvmpipe's early depth test on, is a conservative bound:
// the visible surface at each pixel is at least that near. Atoms near the eye are left out of it.

layout(location = 0) in vec3 Corner;  // template: quad corners (+-1, +-1, 0)
layout(location = 1) in uint Slot;    // atom index in chunk order (per instance)

uniform samplerBuffer ChunkEye;  // per chunk: (origin - eye) in eye space, computed in f64
uniform samplerBuffer Offsets;   // per slot: atom centre minus its chunk's origin, world axes (A)
uniform usamplerBuffer ChunkOf;  // per slot: chunk index
uniform samplerBuffer Radii;     // per slot: radius (A), when PerAtomRadius
uniform bool PerAtomRadius;
uniform float UniformRadius;
uniform mat3 ViewRotation;
uniform mat4 Projection;
uniform float Near;
uniform vec2 TanHalfFov;

out vec3 P;
out vec3 O;
flat out float R;
flat out uint SlotOut;

void main() {
    int k = int(Slot);
    vec3 c = texelFetch(ChunkEye, int(texelFetch(ChunkOf, k).r)).xyz + ViewRotation * texelFetch(Offsets, k).xyz;
    float r = PerAtomRadius ? texelFetch(Radii, k).r : UniformRadius;
    R = r;
    SlotOut = Slot;
    float d = length(c);
    vec3 n = c / d;
    vec3 helper = abs(n.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 u = normalize(cross(helper, n));
    vec3 v = cross(n, u);
#ifdef PREPASS
    P = c + 0.7 * r * (Corner.x * u + Corner.y * v);
    O = P - c;
    // the square's nearest corner must stay well beyond the near plane; otherwise draw nothing
    if (d - r < 2.0 * Near) {
        P = vec3(0.0, 0.0, -1.0);
    }
    gl_Position = Projection * vec4(P, 1.0);
    return;
#endif
    float h = r * (d - r) / sqrt(d * d - r * r);
    vec3 rel = -r * n + h * (Corner.x * u + Corner.y * v);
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
        float z = Near * 1.001;
        P = vec3(Corner.x * TanHalfFov.x * z * 1.01, Corner.y * TanHalfFov.y * z * 1.01, -z);
        O = P - c;
    }
    gl_Position = Projection * vec4(P, 1.0);
}
