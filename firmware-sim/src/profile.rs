//! Device profiles: the memory a part offers and the cost model that turns counted work (int8
//! MACs, skinned vertices, triangles, pixels) into time on it.
//!
//! The cost figures are estimates, not measurements of the part: each states where it comes from
//! (docs/BUDGETS.md has the reasoning at length). They assume kernels written for the core (SMLAD
//! on the Cortex-M7, NEON on the Cortex-A53); this build's portable scalar kernels are slower,
//! which is what the QEMU instruction count beside the estimate shows.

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
    /// The cost model of its core.
    pub cost: CostModel,
}

const KIB: usize = 1024;
const MIB: usize = 1024 * KIB;

/// Cortex-M7 (Armv7E-M, DSP extension, FPv5 single-precision FPU, dual issue).
///
/// int8: CMSIS-NN widens int8 pairs to int16 with SXTB16 and accumulates with SMLAD, two 16×16
/// MACs per instruction, single-cycle on the M7 (Lai, Suda, Chandra, "CMSIS-NN", arXiv:1801.06601;
/// Arm Cortex-M7 TRM, DSP instruction timing). With the loads and the widening around it a
/// sustained 1 MAC/cycle is assumed, half the SMLAD peak. f32: one add or multiply issued per
/// cycle (FPv5-SP, no FMA under the numeric contract): a four-influence blend of position and
/// normal is ~100 flops plus loads, taken as 150 cycles; a pixel ~30 cycles for the edge-function
/// step (i64 on a 32-bit core), depth compare, Lambert shade and RGB565 store; zeroing, one
/// word store per cycle.
const CORTEX_M7: CostModel = CostModel {
    macs_per_cycle: 1.0,
    cycles_per_vertex: 150.0,
    cycles_per_triangle: 250.0,
    cycles_per_pixel: 30.0,
    cycles_per_clear: 2.0,
    fill_bytes_per_cycle: 4.0,
    source: "Cortex-M7: SMLAD dual 16-bit MAC/cycle (CMSIS-NN, arXiv:1801.06601; M7 TRM), \
             1 int8 MAC/cycle sustained assumed; FPv5 1 f32 op/cycle",
};

/// Cortex-M4 (Armv7E-M with SMLAD as the M7, single issue, FPv4-SP): the same kernels, fewer
/// instructions per cycle, so the M7 figures with a slower f32 path.
const CORTEX_M4: CostModel = CostModel {
    macs_per_cycle: 1.0,
    cycles_per_vertex: 200.0,
    cycles_per_triangle: 320.0,
    cycles_per_pixel: 40.0,
    cycles_per_clear: 2.0,
    fill_bytes_per_cycle: 4.0,
    source: "Cortex-M4: SMLAD as on the M7 (CMSIS-NN, arXiv:1801.06601), single issue; FPv4 1 f32 op/cycle",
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

/// The profiles `--profile` knows, smallest first.
pub const PROFILES: [Profile; 4] = [
    Profile {
        name: "stm32f4",
        part: "STM32F407-class Cortex-M4F, 168 MHz, 192 KiB SRAM, 1 MiB flash",
        clock_hz: 168_000_000,
        cores: 1,
        ram: 192 * KIB,
        flash: Some(MIB),
        cost: CORTEX_M4,
    },
    Profile {
        name: "stm32h7",
        part: "STM32H7-class Cortex-M7, 480 MHz, 1 MiB SRAM, 2 MiB flash",
        clock_hz: 480_000_000,
        cores: 1,
        ram: MIB,
        flash: Some(2 * MIB),
        cost: CORTEX_M7,
    },
    Profile {
        name: "imxrt1170",
        // The RT1170 has no internal flash; 16 MiB of external QSPI NOR is an assumption (a common
        // board size), stated in the part line.
        part: "i.MX RT1170-class Cortex-M7, 1 GHz, 2 MiB SRAM, 16 MiB external QSPI flash (assumed)",
        clock_hz: 1_000_000_000,
        cores: 1,
        ram: 2 * MIB,
        flash: Some(16 * MIB),
        cost: CORTEX_M7,
    },
    Profile {
        name: "pi-zero-2w",
        part: "Raspberry Pi Zero 2 W-class Cortex-A53, 4 x 1 GHz, 512 MiB, microSD",
        clock_hz: 1_000_000_000,
        cores: 4,
        ram: 512 * MIB,
        flash: None,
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
