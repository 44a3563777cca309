//! The headless wgpu side: one device, one pipeline (Lambert shading per vertex under a
//! headlight, a key light and the extra light, sRGB-encoded per vertex; for a textured geom its
//! layer of one texture array multiplied in per fragment), a colour target (plain `Rgba8Unorm`
//! holding sRGB-encoded values) and a metric-depth target read back to the CPU each frame.
//!
//! Vulkan first (Mesa's lavapipe on a machine without a GPU), GL as the fallback; the GL
//! backend cannot render to `R32Float`, so there the depth is written as its bits into an
//! `R32Uint` target.

use bytemuck::{Pod, Zeroable};

/// A vertex: world position, world normal, linear RGBA, and texture coordinates with the
/// texture array's layer (negative: untextured).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 4],
    pub uv_layer: [f32; 3],
}

/// The side of every layer of the texture array, px (textures are resampled to it).
pub const TEXTURE_PX: u32 = 256;

/// What the shader is given per frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Uniforms {
    /// Clip from world (column-major).
    pub clip_from_world: [[f32; 4]; 4],
    /// View from world (column-major): depth is −z in it.
    pub view_from_world: [[f32; 4]; 4],
    /// The camera's position (w unused).
    pub eye: [f32; 4],
    /// Towards the key light, world frame (w: its intensity).
    pub key_light: [f32; 4],
    /// Towards the extra light, world frame (w: its intensity, 0 when off).
    pub extra_light: [f32; 4],
}

const SHADER: &str = r#"
struct Uniforms {
    clip_from_world: mat4x4<f32>,
    view_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    key_light: vec4<f32>,
    extra_light: vec4<f32>,
};
@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var stickers: texture_2d_array<f32>;
@group(0) @binding(2) var stickers_sampler: sampler;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
    @location(1) depth: f32,
    @location(2) uv_layer: vec3<f32>,
    @location(3) light: f32,
};

// Lit per vertex (Gouraud): on a CPU rasteriser the fragment work is what costs, and the
// meshes are fine enough for it.
@vertex
fn vs(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>,
      @location(2) color: vec4<f32>, @location(3) uv_layer: vec3<f32>) -> VsOut {
    var o: VsOut;
    o.clip = u.clip_from_world * vec4<f32>(position, 1.0);
    var n = normalize(normal);
    let to_eye = normalize(u.eye.xyz - position);
    // Two-sided: a face seen from behind is lit as its front.
    if (dot(n, to_eye) < 0.0) { n = -n; }
    let head = 0.45 * max(dot(n, to_eye), 0.0);
    let key = u.key_light.w * max(dot(n, normalize(u.key_light.xyz)), 0.0);
    let extra = u.extra_light.w * max(dot(n, normalize(u.extra_light.xyz)), 0.0);
    o.light = 0.25 + head + key + extra;
    // Encoded per vertex (see `shade`).
    o.color = vec4<f32>(srgb(color.rgb * o.light), color.a);
    o.uv_layer = uv_layer;
    o.depth = -(u.view_from_world * vec4<f32>(position, 1.0)).z;
    return o;
}

// The lit colour arrives sRGB-encoded from the vertices and a texel is multiplied in as it is
// stored (encoded): the encoding is nearly a power law, under which the product of encoded
// values is the encoded product. On a CPU rasteriser an encoding per fragment — llvmpipe's
// own for an sRGB target, or one in this shader — costs a third of the frame.
fn shade(i: VsOut) -> vec4<f32> {
    var c = i.color.rgb;
    if (i.uv_layer.z >= 0.0) {
        let layer = i32(i.uv_layer.z + 0.5);
        c = c * textureSampleLevel(stickers, stickers_sampler, i.uv_layer.xy, layer, 0.0).rgb;
    }
    return vec4<f32>(c, 1.0);
}

// Linear to sRGB-encoded.
fn srgb(c: vec3<f32>) -> vec3<f32> {
    let x = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    let lo = x * 12.92;
    let hi = 1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, x <= vec3<f32>(0.0031308));
}

struct FsOut {
    @location(0) color: vec4<f32>,
    @location(1) depth: f32,
};

@fragment
fn fs_float(i: VsOut) -> FsOut {
    var o: FsOut;
    o.color = shade(i);
    o.depth = i.depth;
    return o;
}

struct FsOutUint {
    @location(0) color: vec4<f32>,
    @location(1) depth: u32,
};

@fragment
fn fs_uint(i: VsOut) -> FsOutUint {
    var o: FsOutUint;
    o.color = shade(i);
    o.depth = bitcast<u32>(i.depth);
    return o;
}
"#;

/// Why the renderer could not start or draw.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter (Vulkan or GL): install Mesa's drivers (mesa-vulkan-drivers) \
         or run where a GPU is: {0}"
    )]
    NoAdapter(String),
    #[error("the graphics device could not be opened: {0}")]
    Device(String),
    #[error("reading the frame back failed: {0}")]
    ReadBack(String),
    #[error("no camera '{0}' in this cell (cameras: {1})")]
    NoSuchCamera(String, String),
    #[error("camera: {0}")]
    BadCamera(String),
    #[error("texture '{0}' cannot be drawn: {1}")]
    Texture(String, String),
}

/// The device, the pipeline and the targets of one image size.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    uniforms: wgpu::Buffer,
    depth_format: wgpu::TextureFormat,
    targets: Option<Targets>,
    /// The vertex buffer, kept between frames (grown when a frame needs more).
    vertex_buffer: Option<wgpu::Buffer>,
    /// The adapter, in words.
    pub adapter: String,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gpu")
            .field("adapter", &self.adapter)
            .finish_non_exhaustive()
    }
}

struct Targets {
    size: (u32, u32),
    color: wgpu::Texture,
    depth: wgpu::Texture,
    zbuffer: wgpu::Texture,
    color_read: wgpu::Buffer,
    depth_read: wgpu::Buffer,
    padded_row: u32,
}

/// Plain Unorm: the shader writes sRGB-encoded values itself (see `shade`).
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const ZBUFFER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

impl Gpu {
    /// Opens the first adapter that works: Vulkan, then GL, with `layers` (RGBA bytes of
    /// `TEXTURE_PX`² each, sRGB) as the texture array.
    pub fn new(layers: &[Vec<u8>]) -> Result<Self, RenderError> {
        // Vulkan alone first: probing GL also probes the display servers, which prints
        // complaints on a headless machine.
        let adapter = |backends| {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
            desc.backends = backends;
            let instance = wgpu::Instance::new(desc);
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                ..Default::default()
            }))
        };
        let adapter = adapter(wgpu::Backends::VULKAN)
            .or_else(|_| adapter(wgpu::Backends::GL))
            .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let gl = info.backend == wgpu::Backend::Gl;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ec-studio renderer"),
            required_limits: wgpu::Limits::downlevel_defaults(),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        let depth_format = if gl {
            wgpu::TextureFormat::R32Uint
        } else {
            wgpu::TextureFormat::R32Float
        };
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("uniforms"),
            size: std::mem::size_of::<Uniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // At least two layers: GL takes a one-layer array for a plain 2D texture.
        let count = layers.len().max(2) as u32;
        let extent = wgpu::Extent3d {
            width: TEXTURE_PX,
            height: TEXTURE_PX,
            depth_or_array_layers: count,
        };
        let stickers = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("stickers"),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            // The bytes as stored (sRGB-encoded), not decoded by the sampler: see `shade`.
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (k, rgba) in layers.iter().enumerate() {
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &stickers,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: 0,
                        z: k as u32,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                rgba,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(TEXTURE_PX * 4),
                    rows_per_image: Some(TEXTURE_PX),
                },
                wgpu::Extent3d {
                    width: TEXTURE_PX,
                    height: TEXTURE_PX,
                    depth_or_array_layers: 1,
                },
            );
        }
        let stickers_view = stickers.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("stickers"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&stickers_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x3];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("scene"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some(if gl { "fs_uint" } else { "fs_float" }),
                compilation_options: Default::default(),
                targets: &[
                    Some(COLOR_FORMAT.into()),
                    Some(wgpu::ColorTargetState {
                        format: depth_format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                ],
            }),
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: ZBUFFER_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        Ok(Gpu {
            device,
            queue,
            pipeline,
            bind_group,
            uniforms,
            depth_format,
            targets: None,
            vertex_buffer: None,
            adapter: format!("{} ({:?})", info.name, info.backend),
        })
    }

    fn targets(&mut self, size: (u32, u32)) -> &Targets {
        if self.targets.as_ref().is_none_or(|t| t.size != size) {
            let extent = wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: 1,
            };
            let texture = |label, format, usage| {
                self.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
            let attach = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
            let padded_row = (size.0 * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
                * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
            let read = |label| {
                self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: u64::from(padded_row) * u64::from(size.1),
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            };
            self.targets = Some(Targets {
                size,
                color: texture("color", COLOR_FORMAT, attach),
                depth: texture("depth", self.depth_format, attach),
                zbuffer: texture(
                    "zbuffer",
                    ZBUFFER_FORMAT,
                    wgpu::TextureUsages::RENDER_ATTACHMENT,
                ),
                color_read: read("color read-back"),
                depth_read: read("depth read-back"),
                padded_row,
            });
        }
        self.targets.as_ref().expect("made above")
    }

    /// Draws `vertices` (a triangle list) with `uniforms` into a `size` image: RGBA bytes
    /// (sRGB) and metric depth per pixel (0 where nothing was drawn).
    pub fn draw(
        &mut self,
        vertices: &[Vertex],
        uniforms: &Uniforms,
        size: (u32, u32),
        background: [f64; 3],
    ) -> Result<(Vec<u8>, Vec<f32>), RenderError> {
        self.queue
            .write_buffer(&self.uniforms, 0, bytemuck::bytes_of(uniforms));
        self.targets(size);
        let bytes: &[u8] = bytemuck::cast_slice(vertices);
        let needed = (bytes.len() as u64).max(4);
        if self
            .vertex_buffer
            .as_ref()
            .is_none_or(|b| b.size() < needed)
        {
            self.vertex_buffer = Some(self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("vertices"),
                size: needed.next_power_of_two(),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        let vb = self.vertex_buffer.as_ref().expect("made above");
        if !bytes.is_empty() {
            self.queue.write_buffer(vb, 0, bytes);
        }
        let t = self.targets.as_ref().expect("made above");
        let color_view = t.color.create_view(&Default::default());
        let depth_view = t.depth.create_view(&Default::default());
        let z_view = t.zbuffer.create_view(&Default::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            // Linear, encoded as the shader encodes its colours (the target is plain Unorm).
            let enc = |c: f64| {
                let c = c.clamp(0.0, 1.0);
                if c <= 0.0031308 {
                    12.92 * c
                } else {
                    1.055 * c.powf(1.0 / 2.4) - 0.055
                }
            };
            let [r, g, b] = background.map(enc);
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment {
                        view: &color_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                    Some(wgpu::RenderPassColorAttachment {
                        view: &depth_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                ],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &z_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_vertex_buffer(0, vb.slice(..needed));
            pass.draw(0..vertices.len() as u32, 0..1);
        }
        let extent = wgpu::Extent3d {
            width: size.0,
            height: size.1,
            depth_or_array_layers: 1,
        };
        for (texture, buffer) in [(&t.color, &t.color_read), (&t.depth, &t.depth_read)] {
            encoder.copy_texture_to_buffer(
                texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(t.padded_row),
                        rows_per_image: Some(size.1),
                    },
                },
                extent,
            );
        }
        self.queue.submit([encoder.finish()]);
        // Both read-backs mapped, then one wait for the frame.
        let (tx, rx) = std::sync::mpsc::channel();
        for buffer in [&t.color_read, &t.depth_read] {
            let tx = tx.clone();
            buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        }
        drop(tx);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::ReadBack(e.to_string()))?;
        for r in rx.iter() {
            r.map_err(|e| RenderError::ReadBack(e.to_string()))?;
        }
        let rgba = read_back(&t.color_read, size, t.padded_row)?;
        let raw = read_back(&t.depth_read, size, t.padded_row)?;
        let depth: Vec<f32> = bytemuck::pod_collect_to_vec(&raw);
        Ok((rgba, depth))
    }
}

/// The rows of `buffer` (mapped) without their padding; unmaps it.
fn read_back(
    buffer: &wgpu::Buffer,
    size: (u32, u32),
    padded_row: u32,
) -> Result<Vec<u8>, RenderError> {
    let slice = buffer.slice(..);
    let row = (size.0 * 4) as usize;
    let mut out = Vec::with_capacity(row * size.1 as usize);
    {
        let data = slice
            .get_mapped_range()
            .map_err(|e| RenderError::ReadBack(e.to_string()))?;
        for r in 0..size.1 as usize {
            let start = r * padded_row as usize;
            out.extend_from_slice(&data[start..start + row]);
        }
    }
    buffer.unmap();
    Ok(out)
}
