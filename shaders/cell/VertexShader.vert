// The periodic cell's twelve edges, drawn over the atoms. Corner is a corner of the cell already in
// eye space: the CPU takes it relative to the eye in f64 (as `best` takes the chunk origins), so the
// box sits where the atoms are however far from the origin. Projection is the one the atoms were
// drawn with, so the depth test against them hides the edges behind atoms.

in vec3 Corner;

uniform mat4 Projection;

out float Depth;  // in front of the eye, A (affine along an edge in an orthographic view)

void main() {
    gl_Position = Projection * vec4(Corner, 1.0);
    Depth = -Corner.z;
}
