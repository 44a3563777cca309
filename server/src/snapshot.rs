//! Camera frames as image files: colour as 8-bit RGB PNG, depth as 16-bit greyscale PNG in
//! millimetres (0 = no depth, as a RealSense writes it), and the scene camera a snapshot is
//! taken from by default.

use nalgebra::Point3;
use robot_bridge::CameraFrame;
use robot_bridge::render::{CameraView, RenderError};

/// The default scene camera: beside the table on the robot's right, seeing the arm from the
/// side and the work area in front of it (the puzzle board; the drawer's front and handle,
/// which face the robot).
pub fn scene_camera(size_px: (u32, u32)) -> Result<CameraView, RenderError> {
    CameraView::looking_at(
        Point3::new(0.2, -1.3, 0.85),
        Point3::new(0.4, 0.0, 0.2),
        45.0,
        size_px,
    )
}

fn encode(
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut e = png::Encoder::new(&mut out, width, height);
        e.set_color(color);
        e.set_depth(depth);
        let mut w = e.write_header()?;
        w.write_image_data(data)?;
    }
    Ok(out)
}

/// The frame's colour as PNG bytes.
pub fn color_png(frame: &CameraFrame) -> anyhow::Result<Vec<u8>> {
    let (w, h) = frame.size_px;
    encode(w, h, png::ColorType::Rgb, png::BitDepth::Eight, &frame.rgb)
}

/// The frame's depth as 16-bit PNG bytes, millimetres (clamped to 65.535 m; 0 where none).
pub fn depth_png(frame: &CameraFrame) -> anyhow::Result<Vec<u8>> {
    let (w, h) = frame.size_px;
    let data: Vec<u8> = frame
        .depth_m
        .iter()
        .flat_map(|d| {
            let mm = if d.is_finite() && *d > 0.0 {
                (d * 1000.0).round().clamp(0.0, 65535.0) as u16
            } else {
                0
            };
            mm.to_be_bytes()
        })
        .collect();
    encode(
        w,
        h,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &data,
    )
}

/// An 8-bit RGB PNG's size and pixels (for comparing with a reference).
pub fn read_rgb_png(bytes: &[u8]) -> anyhow::Result<((u32, u32), Vec<u8>)> {
    let mut d = png::Decoder::new(std::io::Cursor::new(bytes));
    d.set_transformations(png::Transformations::EXPAND);
    let mut r = d.read_info()?;
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf)?;
    buf.truncate(info.buffer_size());
    anyhow::ensure!(
        info.color_type == png::ColorType::Rgb && info.bit_depth == png::BitDepth::Eight,
        "not an 8-bit RGB PNG ({:?}, {:?})",
        info.color_type,
        info.bit_depth
    );
    Ok(((info.width, info.height), buf))
}

/// The frame's depth as an 8-bit picture for people: near bright, far dark, black where none.
pub fn depth_preview_png(frame: &CameraFrame) -> anyhow::Result<Vec<u8>> {
    let (w, h) = frame.size_px;
    let valid = frame.depth_m.iter().filter(|d| d.is_finite() && **d > 0.0);
    let (lo, hi) = valid.fold((f32::MAX, 0.0f32), |(lo, hi), d| (lo.min(*d), hi.max(*d)));
    let span = (hi - lo).max(1e-6);
    let data: Vec<u8> = frame
        .depth_m
        .iter()
        .flat_map(|d| {
            let g = if d.is_finite() && *d > 0.0 {
                (255.0 - 215.0 * (d - lo) / span) as u8
            } else {
                0
            };
            [g, g, g]
        })
        .collect();
    encode(w, h, png::ColorType::Rgb, png::BitDepth::Eight, &data)
}

/// A 16-bit greyscale depth PNG's size and millimetres.
pub fn read_depth_png(bytes: &[u8]) -> anyhow::Result<((u32, u32), Vec<u16>)> {
    let d = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut r = d.read_info()?;
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf)?;
    anyhow::ensure!(
        info.color_type == png::ColorType::Grayscale && info.bit_depth == png::BitDepth::Sixteen,
        "not a 16-bit greyscale PNG ({:?}, {:?})",
        info.color_type,
        info.bit_depth
    );
    let mm = buf[..info.buffer_size()]
        .chunks_exact(2)
        .map(|b| u16::from_be_bytes([b[0], b[1]]))
        .collect();
    Ok(((info.width, info.height), mm))
}
