// mesh_vertex.wgsl — the vertex input of the mesh passes: one vertex of the mesh buffer as
// resources.rs writes it (`MeshBuffers::upload`, 48 bytes) and declares it (`VERTEX_ATTRIBUTES`,
// locations 0–3). Prepended, after the lobe file and brdf.wgsl, to the texture-space pass
// (tsl_lighting.wgsl) and to the screen passes (before view.wgsl, whose `vs_main` reads it).

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
}
