//! Device profiles: the memory a part offers and the cost model that turns counted work (int8
//! MACs, skinned vertices, triangles, pixels) into time on it.
//!
//! The cost figures are estimates, not measurements of the part: each states where it comes from
//! (docs/BUDGETS.md has the reasoning at length). The Cortex-M figures are fitted to this build's
//! QEMU Cortex-M7 instruction counts at one instruction per cycle (the same code runs on the M4);
//! the Cortex-A53's assume NEON kernels this build does not have.

/// How counted work turns into cycles on one core.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostModel {
    /// Sustained int8 multiply-accumulates per cycle of a matrix-vector kernel.
    pub macs_per_cycle: f64,
    /// Cycles to blend one vertex and its normal from four bone matrices (f32).
    pub cycles_per_vertex: f64,
    /// Cycles to project, cull and set up one triangle.
    pub cycles_per_triangle: f64,
    /// Cycles per pixel written by the depth test (edge step, depth compare, shade, store).
    pub cycles_per_pixel: f64,
    /// Cycles per framebuffer pixel to clear colour and depth.
    pub cycles_per_clear: f64,
    /// Bytes zeroed per cycle (the decoder clears its buffers at the start of a word).
    pub fill_bytes_per_cycle: f64,
    /// Where the figures come from, for the report.
    pub source: &'static str,
}

/// One device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// The `--profile` name.
    pub name: &'static str,
    /// What it stands for.
    pub part: &'static str,
    /// Core clock.
    pub clock_hz: u64,
    /// Cores the decoder and the renderer can run on (decode and draw pipeline over two).
    pub cores: u32,
    /// RAM the firmware may use for statics and the stack, bytes.
    pub ram: usize,
    /// Flash for code and read-only data, bytes; `None` where storage is a file system.
    pub flash: Option<usize>,
    /// External SDRAM of the board, bytes, where the display's framebuffers live (an LCD
    /// controller scans a whole frame out of it; each band is copied there as it is finished);
    /// `None` for the part alone, whose display keeps its own frame memory (an SPI or 8080
    /// panel that takes the bands).
    pub sdram: Option<usize>,
    /// The cost model of its core.
    pub cost: CostModel,
}

const KIB: usize = 1024;
const MIB: usize = 1024 * KIB;

/// Cortex-M7 (Armv7E-M, DSP extension, single-precision FPU, dual issue), fitted to this build's
/// instruction counts under QEMU (`firmware-sim/m7/run.sh`, docs/BUDGETS.md "Estimate against
/// QEMU"), read at one instruction per cycle:
///
/// - decoding: 4.7 instructions per int8 MAC, the products (2.1–2.2 a MAC in the SXTB16/SMLAD
///   kernel, epilogue included) with the f32 glue around them (quantising, softmax, LayerNorm,
///   the f64 sincos of the position encoding); the frame-token model measures 4.1 a MAC, the
///   joint-token one 5.4 (its glue grows with 50 tokens a frame);
/// - a vertex of the level drawn: 350 (skinning position and normal, the depth fit, projection and
///   Lambert shade); a triangle: 420 (cull, box, set-up, and its share of the five 48-row
///   band passes: the chunk row index, and the set-up again where it spans two bands); a pixel
///   written: 207 (the per-pixel edge tests of its triangle's box and the depth-tested,
///   interpolated colour); a cleared pixel 2.5; fitted on the three levels of the bundled avatar (vertices and triangles fall together
///   from level to level, so the split between them comes from the per-op counts);
/// - the start of a word beyond its MACs, priced per byte of the decoder's plan: 0.7 bytes an
///   instruction, fitted on the two models' starts (`memclr` itself stores a word every two
///   instructions; the rest is the start's own glue, which grows with the plan: the joint-token
///   model's 1.0 MB of KV rings).
///
/// A Cortex-M7 issues up to two instructions a cycle, so a part runs this code in fewer cycles
/// than these; one per cycle is the plain, conservative reading.
const CORTEX_M7: CostModel = CostModel {
    macs_per_cycle: 1.0 / 4.7,
    cycles_per_vertex: 350.0,
    cycles_per_triangle: 420.0,
    cycles_per_pixel: 207.0,
    cycles_per_clear: 2.5,
    fill_bytes_per_cycle: 0.7,
    source: "Cortex-M7: fitted to this build's QEMU Cortex-M7 instruction counts (SXTB16/SMLAD \
             int8 kernel with its f32 glue, 4.7 instructions a MAC; 350 a vertex, 420 a triangle, \
             207 a pixel) at 1 instruction/cycle",
};

/// Cortex-M4 (Armv7E-M like the M7, single issue, FPv4-SP with VSQRT): the same image, so the
/// same instruction counts; single issue makes one instruction per cycle the expected rate.
const CORTEX_M4: CostModel = CostModel {
    source: "Cortex-M4: the Cortex-M7 image's QEMU instruction counts (same code, Armv7E-M) at \
             1 instruction/cycle (single issue)",
    ..CORTEX_M7
};

/// Cortex-A53 (Armv8.0-A, no SDOT): NEON widens int8 to int16 and accumulates with SMLAL/SMLAL2,
/// four 16×16→32 MACs per 64-bit half; the A53's NEON datapath is 64 bits wide, so a 128-bit
/// instruction takes two cycles (Arm Cortex-A53 TRM, "Advanced SIMD and floating-point"): 4
/// MACs/cycle peak, 2 sustained assumed. f32: two lanes per cycle, so about half the M7's cycles
/// per vertex; the raster stays scalar; zeroing, one 64-bit store per cycle.
const CORTEX_A53: CostModel = CostModel {
    macs_per_cycle: 2.0,
    cycles_per_vertex: 80.0,
    cycles_per_triangle: 150.0,
    cycles_per_pixel: 15.0,
    cycles_per_clear: 1.0,
    fill_bytes_per_cycle: 8.0,
    source: "Cortex-A53: NEON SMLAL 4 int16 MACs per 64-bit cycle (A53 TRM), 2 int8 MACs/cycle \
             sustained assumed; 2 f32 lanes/cycle",
};

const STM32H7: Profile = Profile {
    name: "stm32h7",
    part: "STM32H7-class Cortex-M7, 480 MHz, 1 MiB SRAM, 2 MiB flash",
    clock_hz: 480_000_000,
    cores: 1,
    ram: MIB,
    flash: Some(2 * MIB),
    sdram: None,
    cost: CORTEX_M7,
};

const IMXRT1170: Profile = Profile {
    name: "imxrt1170",
    // The RT1170 has no internal flash; 16 MiB of external QSPI NOR is an assumption (a common
    // board size), stated in the part line.
    part: "i.MX RT1170-class Cortex-M7, 1 GHz, 2 MiB SRAM, 16 MiB external QSPI flash (assumed)",
    clock_hz: 1_000_000_000,
    cores: 1,
    ram: 2 * MIB,
    flash: Some(16 * MIB),
    sdram: None,
    cost: CORTEX_M7,
};

/// The profiles `--profile` knows, smallest first; a `-sdram` variant is its part on a board
/// with external SDRAM for the display, as the vendors' own display boards have it.
pub const PROFILES: [Profile; 6] = [
    Profile {
        name: "stm32f4",
        part: "STM32F407-class Cortex-M4F, 168 MHz, 192 KiB SRAM, 1 MiB flash",
        clock_hz: 168_000_000,
        cores: 1,
        ram: 192 * KIB,
        flash: Some(MIB),
        sdram: None,
        cost: CORTEX_M4,
    },
    STM32H7,
    Profile {
        name: "stm32h7-sdram",
        // STM32H747I-DISCO: a 256-Mbit SDRAM on the FMC beside its 4" LCD (ST UM2411).
        part: "STM32H7-class Cortex-M7, 480 MHz, 1 MiB SRAM, 2 MiB flash, 32 MiB external SDRAM \
               on the FMC for the display (as on the STM32H747I-DISCO)",
        sdram: Some(32 * MIB),
        ..STM32H7
    },
    IMXRT1170,
    Profile {
        name: "imxrt1170-sdram",
        // MIMXRT1170-EVKB: two 256-Mbit SDRAMs (W9825G6KH) on the SEMC (NXP's board notes).
        part: "i.MX RT1170-class Cortex-M7, 1 GHz, 2 MiB SRAM, 16 MiB external QSPI flash \
               (assumed), 64 MiB external SDRAM on the SEMC for the display (as on the \
               MIMXRT1170-EVKB)",
        sdram: Some(64 * MIB),
        ..IMXRT1170
    },
    Profile {
        name: "pi-zero-2w",
        part: "Raspberry Pi Zero 2 W-class Cortex-A53, 4 x 1 GHz, 512 MiB, microSD",
        clock_hz: 1_000_000_000,
        cores: 4,
        ram: 512 * MIB,
        flash: None,
        sdram: None,
        cost: CORTEX_A53,
    },
];

/// The profile called `name`.
pub fn find(name: &str) -> Option<&'static Profile> {
    PROFILES.iter().find(|p| p.name == name)
}

/// The names, for a usage line.
pub fn names() -> String {
    PROFILES.map(|p| p.name).join(", ")
}
