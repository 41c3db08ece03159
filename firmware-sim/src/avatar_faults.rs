//! Fault injection for the avatar frame (STYLE.md): every working buffer of [`avatar::draw`] one
//! entry short must give the typed capacity error naming exactly what the bundled avatar needs
//! (13,524 vertices at level 0, a band of 320 × 48 pixels), never a panic or a partial frame.

use stgt_core::Error;
use stgt_core::ik::IkState;
use stgt_core::raster::ScreenVertex;
use stgt_firmware::avatar::{self, AVATAR, BAND_ROWS, Buffers, FRAME, HEIGHT, WIDTH};
use stgt_weights::avatar::AvatarView;

const VERTICES: usize = 13_524;
const TRIANGLES: usize = 27_036;
const BAND: usize = WIDTH * BAND_ROWS;
/// The band index of the full mesh: one entry per 16 triangles.
const CHUNKS: usize = TRIANGLES.div_ceil(16);

/// Heap-backed buffers with the given lengths (tests only; the binary uses the static storage).
struct Owned {
    posed: Vec<[f32; 3]>,
    posed_normals: Vec<[f32; 3]>,
    scratch: Vec<ScreenVertex>,
    chunk_rows: Vec<[i16; 2]>,
    color: Vec<u16>,
    depth: Vec<u16>,
    poser: Box<stgt_core::avatar::Poser>,
}

impl Owned {
    fn new(short: Option<usize>) -> Owned {
        let len = |k: usize, n: usize| if short == Some(k) { n - 1 } else { n };
        Owned {
            posed: vec![[0.0; 3]; len(0, VERTICES)],
            posed_normals: vec![[0.0; 3]; len(1, VERTICES)],
            scratch: vec![ScreenVertex::default(); len(2, VERTICES)],
            color: vec![0; len(3, BAND)],
            depth: vec![0; len(4, BAND)],
            chunk_rows: vec![[0; 2]; len(5, CHUNKS)],
            poser: Box::default(),
        }
    }

    fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            mesh: stgt_core::avatar::Buffers {
                rest_normals: &mut [],
                posed: &mut self.posed,
                posed_normals: &mut self.posed_normals,
                scratch: &mut self.scratch,
                chunk_rows: &mut self.chunk_rows,
                poser: &mut self.poser,
            },
            color: &mut self.color,
            depth: &mut self.depth,
        }
    }
}

#[test]
fn the_embedded_frame_draws_the_same_raised_hand_twice() {
    let view = AvatarView::parse(AVATAR).unwrap();
    let full = view.full();
    assert_eq!(
        (full.vertex_count(), full.triangle_count()),
        (VERTICES, TRIANGLES)
    );
    let mut b = Owned::new(None);
    let first = avatar::draw(&view, &FRAME, &mut IkState::new(), &mut b.buffers()).unwrap();
    // The upper body fills a large part of the panel (render's gsg B frame 12 covers ~19,000).
    assert!(first.covered > 15_000, "{first:?}");
    assert_eq!(
        first.stats.drawn + first.stats.culled + first.stats.skipped,
        TRIANGLES
    );
    // Raised right hand beside the face: skin in the top third of the panel, left of the head
    // (the signer's right is the image's left; the slimmer clothed avatar puts the hand at 30–37 %
    // of the width, so the region reaches 40 %). The top band (rows 0–47 of 240) is drawn first
    // and then reused, so this draws level 0 again whole to look at.
    let mut color = vec![0u16; WIDTH * HEIGHT];
    let mut depth = vec![0u16; WIDTH * HEIGHT];
    {
        use stgt_core::avatar::{Fit, Framing, Pipeline};
        use stgt_core::raster::{Color, Target};
        let mut t = Target::new(WIDTH, HEIGHT, Color::Rgb565(&mut color), &mut depth).unwrap();
        let mut p = Pipeline::start(&view, 0, b.buffers().mesh).unwrap();
        let mut lifted = [[0.0; 3]; stgt_core::graph::JOINTS];
        stgt_core::ik::lift_planar(&view, &FRAME, &mut lifted);
        p.pose(&lifted).unwrap();
        let mut fit = Fit::new(p.landmarks(), Framing::DEVICE);
        p.fit(&mut fit);
        p.draw(&fit.camera(WIDTH, HEIGHT), &mut t).unwrap();
    }
    let mut hash = stgt_core::hash::Fnv1a32::new();
    color.iter().for_each(|px| hash.bytes(&px.to_le_bytes()));
    assert_eq!(
        hash.finish(),
        first.checksum,
        "the bands are the whole image"
    );
    // For looking at: the frame as a binary PPM in the temp dir.
    let mut ppm = format!("P6 {WIDTH} {HEIGHT} 255\n").into_bytes();
    for &p in &color {
        let c = |v: u16, bits: u32| {
            ((u32::from(v) * 255 + ((1 << bits) - 1) / 2) / ((1 << bits) - 1)) as u8
        };
        ppm.extend([c(p >> 11, 5), c((p >> 5) & 63, 6), c(p & 31, 5)]);
    }
    std::fs::write(std::env::temp_dir().join("stgt-firmware-frame.ppm"), ppm).unwrap();
    let bg = stgt_core::raster::pack_rgb565(avatar::BACKGROUND);
    let upper_left = (0..HEIGHT / 3)
        .flat_map(|y| (0..WIDTH * 2 / 5).map(move |x| y * WIDTH + x))
        .filter(|&i| color[i] != bg)
        .count();
    assert!(upper_left > 300, "{upper_left}");
    // Bit-identical on a second run from fresh buffers and state.
    let mut again = Owned::new(None);
    let second = avatar::draw(&view, &FRAME, &mut IkState::new(), &mut again.buffers()).unwrap();
    assert_eq!(first, second);
    assert_eq!(b.color, again.color);
}

#[test]
fn every_undersized_buffer_is_a_typed_error() {
    let view = AvatarView::parse(AVATAR).unwrap();
    let needs = [VERTICES, VERTICES, VERTICES, BAND, BAND, CHUNKS];
    for (k, needed) in needs.into_iter().enumerate() {
        let mut b = Owned::new(Some(k));
        let r = avatar::draw(&view, &FRAME, &mut IkState::new(), &mut b.buffers());
        assert_eq!(
            r,
            Err(Error::CapacityExceeded {
                needed,
                max: needed - 1
            }),
            "buffer {k}"
        );
        // Rejected before anything was written.
        assert!(b.color.iter().all(|&p| p == 0), "buffer {k}");
    }
}

/// The device frame of every level, pixel for pixel: framebuffer FNV-1a and raster counts. The
/// Cortex-M7 image prints the same checksums (`m7/run.sh`, "drew LOD"), which is how the FPU and
/// DSP paths are known to draw what the host draws. A change to skinning, raster or the avatar
/// file that moves a pixel must say why and update these (last: the brows at rest, issue 28).
#[test]
fn device_frames_are_the_committed_pixels() {
    const FRAMES: [(u32, usize, usize, usize, usize); 3] = [
        // checksum, drawn, culled, skipped, pixels written
        (0xfc27_dd26, 16_053, 10_610, 373, 18_023),
        (0x8a4e_b5fd, 7_504, 5_974, 40, 18_042),
        (0xd0f9_a4f0, 3_658, 3_098, 2, 18_011),
    ];
    let view = AvatarView::parse(AVATAR).unwrap();
    let mut got = Vec::new();
    for lod in 0..view.lod_count() {
        let mut owned = Owned::new(None);
        let f = avatar::draw_lod(
            &view,
            &FRAME,
            lod,
            &mut IkState::new(),
            &mut owned.buffers(),
        )
        .unwrap();
        got.push((
            f.checksum,
            f.stats.drawn,
            f.stats.culled,
            f.stats.skipped,
            f.stats.pixels,
        ));
    }
    assert_eq!(
        got, FRAMES,
        "(checksum, drawn, culled, skipped, pixels) per level"
    );
}
