// v0: the proxy corner is passed through unchanged. Every atom's cube is the same unit cube (side 1)
// at the origin, so all of them land on top of each other: "only one" cube, though all atoms are drawn.
// The `#version` line is prepended by the program at run time.

uniform mat4 ModelView;   // world -> eye
uniform mat4 Projection;  // eye -> clip

in vec3 Corner;           // coord_attribute: one corner of the shared unit-cube template
in vec3 Color;            // couleurs_attribute: this atom's colour (one value per instance)

flat out vec3 FlatColor;
flat out uint AtomIndex;  // picking: which atom this fragment belongs to

void main() {
    FlatColor = Color;
    AtomIndex = uint(gl_InstanceID);
    gl_Position = Projection * ModelView * vec4(Corner, 1.0);
}
