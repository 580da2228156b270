// The cell's edges: one flat colour, and no atom in the picking target.

uniform vec3 Colour;

layout(location = 0) out vec4 FragColor;
layout(location = 1) out uint AtomId;   // 0 = background: an edge is no atom

void main() {
    FragColor = vec4(Colour, 1.0);
    AtomId = 0u;
}
