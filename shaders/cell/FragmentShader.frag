// The cell's edges: one flat colour (the picking target keeps the atoms under them: its writes are
// masked while the edges are drawn). DepthFromEye: the depth of best's fast path in an orthographic
// view, Near / depth in front of its eye (which lies Shift behind the camera's), nearest for what
// lies before that eye.

uniform vec3 Colour;
uniform bool DepthFromEye;
uniform float Near;
uniform float Shift;

in float Depth;

layout(location = 0) out vec4 FragColor;

void main() {
    FragColor = vec4(Colour, 1.0);
    gl_FragDepth = DepthFromEye ? Near / max(Depth + Shift, Near) : gl_FragCoord.z;
}
