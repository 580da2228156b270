// v3: the v2 vertex shader, unchanged. What changes is the program: each new frame of the
// trajectory is streamed into positions_attribute (12 bytes per atom), so the molecule moves.
//
// (v2) the cube is scaled to side 2r so that it encloses the sphere of radius r (a cube of side 1
// cannot hold a sphere of radius 1.2), translated to the atom centre, and the fragment shader is
// handed, in eye space, the fragment's position F on the proxy and the sphere centre C.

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
