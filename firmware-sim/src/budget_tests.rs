//! The profile report's promises: no heap on the device path, and an overflow named rather than a
//! crash when a profile is too small.

use crate::budget::{self, Estimate, MODELS};
use crate::{heap, profile};

#[test]
fn the_device_path_makes_no_heap_allocation_and_fits_the_stm32h7_at_the_smallest_lod() {
    let lods = stgt_weights::avatar::AvatarView::parse(crate::avatar::AVATAR)
        .unwrap()
        .lod_count();
    let m = budget::measure(MODELS[0], "BERLIN", lods - 1).unwrap();
    assert_eq!(m.heap_calls, 0);
    assert!(m.frames >= 1 && m.macs.frames.len() == m.frames);
    assert!(m.macs.max() >= m.macs.mean() && m.macs.mean() > 0);
    assert!(m.stack.iter().all(Option::is_some), "{:?}", m.stack);
    let e = Estimate::new(&m, profile::find("stm32h7").unwrap());
    assert_eq!(e.overflow_line(), None, "{e}");
    // The JSON is one object with the promised fields.
    let json = e.json(None);
    assert!(json.starts_with('{') && json.ends_with('}'));
    assert!(
        json.contains("\"heap_allocations\":0")
            && json.contains("\"fits\":true")
            && json.ends_with("\"qemu\":null}")
    );
}

#[test]
fn an_allocation_on_the_device_path_is_caught() {
    // What the report does around the device path, with a path that allocates on purpose.
    let (_, calls) = heap::count(|| std::hint::black_box(String::from("heap")));
    assert_eq!(calls, 1);
}

#[test]
fn a_profile_too_small_names_what_overflows() {
    let m = budget::measure(MODELS[0], "BERLIN", 0).unwrap();
    let small = profile::find("stm32f4").unwrap();
    let e = Estimate::new(&m, small);
    let line = e
        .overflow_line()
        .expect("the full avatar cannot fit 192 KiB");
    assert!(
        line.contains("RAM needs") && line.contains("stm32f4 has 196608"),
        "{line}"
    );
    assert!(
        line.contains("decoder plan") && line.contains("framebuffer"),
        "{line}"
    );
    assert!(line.contains("flash needs"), "{line}");
}
