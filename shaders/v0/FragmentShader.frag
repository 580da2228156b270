// v0: flat colour. The depth is the proxy's (the rasteriser's gl_FragCoord.z).

flat in vec3 FlatColor;
flat in uint AtomIndex;

layout(location = 0) out vec4 FragColor;
layout(location = 1) out uint AtomId;   // picking target: atom index + 1 (0 = background)

void main() {
    FragColor = vec4(FlatColor, 1.0);
    AtomId = AtomIndex + 1u;
}
