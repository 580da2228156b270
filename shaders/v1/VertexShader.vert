// v1: a new input attribute, `Trans`, carries the atom centre (positions_attribute, one value per
// instance); the corner is translated by it, so each atom gets its own unit cube at the right place.

uniform mat4 ModelView;   // world -> eye
uniform mat4 Projection;  // eye -> clip

in vec3 Corner;           // coord_attribute: one corner of the shared unit-cube template
in vec3 Color;            // couleurs_attribute: this atom's colour
in vec3 Trans;            // positions_attribute: this atom's centre (Å)

flat out vec3 FlatColor;
flat out uint AtomIndex;  // picking: which atom this fragment belongs to

void main() {
    FlatColor = Color;
    AtomIndex = uint(gl_InstanceID);
    gl_Position = Projection * ModelView * vec4(Corner + Trans, 1.0);
}
