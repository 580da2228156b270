// v4: solve the ray-sphere system completely. With v = F - E (E = 0) and A = F,
//     v.v t^2 + 2 v.(A - C) t + (A - C).(A - C) - r^2 = 0
// has the nearest root t = (-v.(A - C) - sqrt(disc)) / v.v; the hit is S = A + t v, the normal S - C.
// The colour is lit by light(colour, view, normal), and gl_FragDepth is written from S
// projected, so overlapping spheres cut each other where their surfaces really cross.
// Orthographic: the rays are parallel, so v = (0, 0, -1) from every A = F; the same roots.

uniform mat4 Projection;      // eye -> clip
uniform vec3 LightDirection;  // eye space, unit, pointing from the scene toward the light
uniform float LightIntensity; // 1.0 by default
uniform bool Orthographic;    // parallel rays along -z instead of rays from the eye

in vec3 F;
flat in vec3 C;
flat in float R;
flat in vec3 FlatColor;
flat in uint AtomIndex;

layout(location = 0) out vec4 FragColor;
layout(location = 1) out uint AtomId;   // picking target: atom index + 1 (0 = background)

#ifdef ATOMCAST_GL4
// GL 4.2+: the hit lies behind the proxy face, so depth only grows (lets a driver keep early-Z).
layout(depth_greater) out float gl_FragDepth;
#endif

// Blinn-Phong with an ambient term; `view` points from the surface to the viewer.
vec3 light(vec3 colour, vec3 view, vec3 normal) {
    vec3 n = normalize(normal);
    vec3 l = normalize(LightDirection);
    vec3 h = normalize(l + view);
    float diffuse = max(dot(n, l), 0.0);
    float specular = diffuse > 0.0 ? pow(max(dot(n, h), 0.0), 48.0) : 0.0;
    float ambient = 0.25;
    return colour * (ambient + 0.75 * LightIntensity * diffuse) + vec3(0.35 * LightIntensity * specular);
}

void main() {
    vec3 v = Orthographic ? vec3(0.0, 0.0, -1.0) : F;   // F - E with E = 0, or along -z
    vec3 ac = F - C;            // A - C with A = F
    float a = dot(v, v);
    float half_b = dot(v, ac);
    float c = dot(ac, ac) - R * R;
    float discriminant = half_b * half_b - a * c;
    if (discriminant < 0.0) {
        discard;
    }
    float t = (-half_b - sqrt(discriminant)) / a;   // nearest of the two roots
    vec3 S = F + t * v;
    vec3 normal = S - C;
    vec3 view = Orthographic ? vec3(0.0, 0.0, 1.0) : normalize(-S);
    FragColor = vec4(clamp(light(FlatColor, view, normal), 0.0, 1.0), 1.0);
    AtomId = AtomIndex + 1u;

    vec4 clip = Projection * vec4(S, 1.0);
    float ndc_z = clip.z / clip.w;
    gl_FragDepth = 0.5 * (gl_DepthRange.diff * ndc_z + gl_DepthRange.near + gl_DepthRange.far);
}
