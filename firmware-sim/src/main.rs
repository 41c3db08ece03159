//! Firmware simulator: runs stgt-core from `static` buffers as a device would.

fn main() {
    println!("joints: {}", stgt_core::graph::JOINTS);
}
