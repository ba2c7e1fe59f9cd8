// mesh_vertex.wgsl — the vertex layout of the mesh buffer (renderer.rs uploads it in this
// order), shared by the texture-space pass and the screen passes. Prepended before them.

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
}
