// v2: cast the ray from the eye E (the eye-space origin) through F and keep the fragment only where
// it meets the sphere. With direction v = F - E and the point A = F on the line (already next to the
// sphere, which avoids the cancellation of the textbook form), the points A + t v of the sphere solve
//     v.v t^2 + 2 v.(A - C) t + (A - C).(A - C) - r^2 = 0.
// In an orthographic view the rays are parallel: v = (0, 0, -1) from every A = F, the same roots.
// No real root: the ray misses, discard. The colour is flat and the depth is still the proxy's, so
// where two spheres overlap the wrong one can win (v4 fixes that).

in vec3 F;
flat in vec3 C;
flat in float R;
flat in vec3 FlatColor;
flat in uint AtomIndex;

uniform bool Orthographic;  // parallel rays along -z instead of rays from the eye

layout(location = 0) out vec4 FragColor;
layout(location = 1) out uint AtomId;   // picking target: atom index + 1 (0 = background)

void main() {
    vec3 v = Orthographic ? vec3(0.0, 0.0, -1.0) : F;  // F - E with E = 0, or along -z
    vec3 ac = F - C;            // A - C with A = F
    float a = dot(v, v);
    float half_b = dot(v, ac);
    float c = dot(ac, ac) - R * R;
    float discriminant = half_b * half_b - a * c;
    if (discriminant < 0.0) {
        discard;
    }
    FragColor = vec4(FlatColor, 1.0);
    AtomId = AtomIndex + 1u;
}
