#version 450
// The key light's shadow map: the deformed opaque surfaces drawn from the light, depth only.
layout(location = 0) in vec3 inPosition;  // mm, face frame (the deformer's output buffer)

layout(push_constant) uniform Push { mat4 lightViewProjection; };

void main() { gl_Position = lightViewProjection * vec4(inPosition, 1.0); }
