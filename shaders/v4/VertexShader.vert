// v4: the v2 vertex shader, unchanged: a cube of side 2r around each atom, and the eye-space
// fragment position F and sphere centre C handed to the fragment shader.

uniform mat4 ModelView;   // world -> eye
uniform mat4 Projection;  // eye -> clip

in vec3 Corner;           // coord_attribute: corner of the shared unit-cube template (±0.5)
in vec3 Color;            // couleurs_attribute: this atom's colour
in vec3 Trans;            // positions_attribute: this atom's centre (Å)
in float Radius;          // sphere radius (Å): 1.2 for every atom unless --radius says otherwise

out vec3 F;               // eye-space position of the proxy point (interpolated: the fragment's)
flat out vec3 C;          // eye-space sphere centre
flat out float R;         // sphere radius
flat out vec3 FlatColor;
flat out uint AtomIndex;  // picking: which atom this fragment belongs to

void main() {
    vec4 eye = ModelView * vec4(Trans + Corner * (2.0 * Radius), 1.0);
    F = eye.xyz;
    C = (ModelView * vec4(Trans, 1.0)).xyz;
    R = Radius;
    FlatColor = Color;
    AtomIndex = uint(gl_InstanceID);
    gl_Position = Projection * eye;
}
