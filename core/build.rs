//! Sets `stgt_armv7em` on Armv7E-M targets (Cortex-M4/M7: `thumbv7em-none-eabi[hf]`), which have
//! the DSP extension the int8 kernel `quant::Kernel::ArmDsp` is written for. Stable Rust does not
//! expose Arm's `dsp` target feature to `cfg`, so the target name decides. `stgt_vfp` marks the
//! hard-float ones (`…-eabihf`), whose FPU has `VSQRT.F32` (`math::sqrt`).
fn main() {
    println!("cargo::rustc-check-cfg=cfg(stgt_armv7em)");
    println!("cargo::rustc-check-cfg=cfg(stgt_vfp)");
    println!("cargo::rerun-if-env-changed=TARGET");
    let target = std::env::var("TARGET").unwrap_or_default();
    if target.starts_with("thumbv7em-") {
        println!("cargo::rustc-cfg=stgt_armv7em");
        if target.ends_with("-eabihf") {
            println!("cargo::rustc-cfg=stgt_vfp");
        }
    }
}
