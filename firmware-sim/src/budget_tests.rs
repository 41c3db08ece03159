//! The profile report's promises: no heap on the device path (an allocation fails the run), and
//! an overflow named rather than a crash when a profile is too small.

use crate::budget::{self, Estimate, MODELS};
use crate::profile::{self, Profile};
use crate::{cli, heap};

fn smallest_lod() -> usize {
    let view = stgt_weights::avatar::AvatarView::parse(stgt_firmware::avatar::AVATAR).unwrap();
    view.lod_count() - 1
}

#[test]
fn the_device_path_makes_no_heap_allocation_and_the_report_says_what_fits() {
    let m = budget::measure(MODELS[0], None, "BERLIN", smallest_lod()).unwrap();
    assert_eq!(m.heap_calls, 0);
    assert!(m.frames >= 1 && m.macs.frames.len() == m.frames);
    assert!(m.macs.max() >= m.macs.mean() && m.macs.mean() > 0);
    assert!(m.stack.iter().all(Option::is_some), "{:?}", m.stack);
    // 2 MiB of SRAM holds the default model's plan, the avatar and the framebuffer.
    let e = Estimate::new(&m, profile::find("imxrt1170").unwrap());
    assert_eq!(e.overflow_line(), None, "{e}");
    assert!(cli::verdict(&m, &e).is_ok());
    let json = e.json(None);
    assert!(
        json.starts_with('{') && json.ends_with("\"qemu\":null}"),
        "{json}"
    );
    assert!(json.contains("\"heap_allocations\":0") && json.contains("\"fits\":true"));
    // The STM32H7's 1 MiB holds the lowest level (its own vertices, read in place, drawn in
    // bands), even with this host build's larger painted stack.
    let e = Estimate::new(&m, profile::find("stm32h7").unwrap());
    assert_eq!(e.overflow_line(), None, "{e}");
    assert!(e.ram <= 1 << 20, "{e}");
}

#[test]
fn an_sdram_variant_holds_the_display_framebuffers_there_and_checks_them() {
    let m = budget::measure(MODELS[0], None, "BERLIN", smallest_lod()).unwrap();
    let (alone, board) = (
        profile::find("stm32h7").unwrap(),
        profile::find("stm32h7-sdram").unwrap(),
    );
    let (a, b) = (Estimate::new(&m, alone), Estimate::new(&m, board));
    // The same part: the same SRAM need and the same time; the display's two frames are extra.
    assert_eq!((a.ram, a.sdram, a.cycles), (b.ram, 0, b.cycles));
    assert_eq!(b.sdram, 2 * 320 * 240 * 2);
    assert!(
        b.to_string().contains("SDRAM: 307200 bytes of 33554432"),
        "{b}"
    );
    assert!(!a.to_string().contains("SDRAM"), "{a}");
    assert!(
        b.json(None)
            .contains("\"sdram\":{\"total\":307200,\"available\":33554432}")
    );
    assert!(a.json(None).contains("\"sdram\":null"));
    // A board whose SDRAM cannot hold them is told so.
    let small = Profile {
        sdram: Some(64 << 10),
        ..*board
    };
    let line = Estimate::new(&m, &small).overflow_line().unwrap();
    assert!(line.contains("SDRAM needs 307200 bytes"), "{line}");
    assert!(
        budget::markdown_row(&Estimate::new(&m, board)).contains("+ SDRAM 300 KiB of 32768 KiB"),
        "{}",
        budget::markdown_row(&b)
    );
}

#[test]
fn an_allocation_on_the_device_path_fails_the_run() {
    let mut m = budget::measure(MODELS[0], None, "BERLIN", smallest_lod()).unwrap();
    // What `measure` does around the device path, with a path that allocates on purpose.
    let (_, calls) = heap::count(|| std::hint::black_box(String::from("heap")));
    m.heap_calls = calls;
    let e = Estimate::new(&m, profile::find("pi-zero-2w").unwrap());
    let err = cli::verdict(&m, &e).unwrap_err();
    assert!(err.contains("made 1 heap allocations"), "{err}");
}

#[test]
fn a_profile_too_small_names_what_overflows() {
    let m = budget::measure(MODELS[0], None, "BERLIN", 0).unwrap();
    let e = Estimate::new(&m, profile::find("stm32f4").unwrap());
    let line = e
        .overflow_line()
        .expect("the full avatar cannot fit 192 KiB");
    assert!(
        line.contains("RAM needs") && line.contains("stm32f4 has 196608"),
        "{line}"
    );
    assert!(
        line.contains("decoder plan") && line.contains("band buffer"),
        "{line}"
    );
    assert!(
        cli::verdict(&m, &e)
            .unwrap_err()
            .contains("does not fit stm32f4")
    );
    // Flash too: a part with less flash than the model file itself.
    let tiny = Profile {
        name: "tiny",
        flash: Some(64 << 10),
        ..profile::PROFILES[0]
    };
    let e = Estimate::new(&m, &tiny);
    let line = e.overflow_line().unwrap();
    assert!(
        line.contains("flash needs") && line.contains("model 297986"),
        "{line}"
    );
}

#[test]
fn the_joint_token_model_is_measured_outside_the_static_storage() {
    // Its plan (1.13 MB, mostly KV caches) exceeds this build's static decoder storage: the buffers are
    // reserved once at start-up, and the device path still makes no allocation.
    let m = budget::measure(MODELS[1], None, "BERLIN", smallest_lod()).unwrap();
    assert!(!m.static_decoder);
    assert_eq!(m.heap_calls, 0);
    // 50 tokens per frame against one: far more work per frame than the frame-token decoder.
    let frame_token = budget::measure(MODELS[0], None, "BERLIN", smallest_lod()).unwrap();
    assert!(m.macs.mean() > 10 * frame_token.macs.mean());
    // Its int8 KV ring of 160 frames keeps the plan within 1.25 MiB, so the RT1170's 2 MiB holds
    // it with the full avatar (issue 22).
    assert!(m.decoder_ram() <= 5 << 18, "{}", m.decoder_ram());
    let full = budget::measure(MODELS[1], None, "BERLIN", 0).unwrap();
    let e = Estimate::new(&full, profile::find("imxrt1170").unwrap());
    assert_eq!(e.overflow_line(), None, "{e}");
}

#[test]
fn bad_arguments_are_one_line_each() {
    let run = |args: &[&str]| {
        let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        cli::run(&args).unwrap_err()
    };
    let e = run(&["--profile", "nope"]);
    assert!(
        e.starts_with("unknown profile nope; known: stm32f4, stm32h7"),
        "{e}"
    );
    let e = run(&["--profile", "stm32h7", "--lod", "9"]);
    assert!(
        e.starts_with("the avatar has levels of detail 0 to "),
        "{e}"
    );
    assert!(run(&["--text", "AB"]).starts_with("--profile NAME is required"));
    assert!(run(&["budget", "--wat"]).starts_with("unknown argument --wat"));
}

#[test]
fn playback_is_real_time_decode_ahead_or_too_slow_as_the_period_allows() {
    use crate::budget::Playback;
    let m = budget::measure(MODELS[0], None, "BERLIN", smallest_lod()).unwrap();
    let h7 = profile::find("stm32h7").unwrap();
    assert!(matches!(
        Estimate::new(&m, h7).playback,
        Playback::RealTime { .. }
    ));
    // The period is the model's own: the bundled model is 12.5 fps, 80 ms a frame.
    assert_eq!(m.fps, 12.5);
    let period = 1.0 / m.fps;
    // Ten frames of 1.5 periods' decoding each on one core: it must run ahead. Playback may start
    // once the last frame is ready in time: start + 10 · 1.5 periods − 9 · (period − draw), then
    // one draw.
    let mut slow = m.clone();
    let per_frame = 1.5 * period * h7.clock_hz as f64 * h7.cost.macs_per_cycle;
    slow.macs.frames = vec![per_frame as u64; 10];
    slow.frames = 10;
    let e = Estimate::new(&slow, h7);
    let want = e.start + 10.0 * e.decode_max - 9.0 * (period - e.draw) + e.draw;
    match e.playback {
        Playback::DecodeAhead { latency } => {
            assert!((latency - want).abs() < 1e-6, "{latency} {want}")
        }
        other => panic!("{other:?}"),
    }
    // With a second core drawing, the decoding core has the whole period.
    let pi = Profile {
        clock_hz: h7.clock_hz,
        cost: h7.cost,
        ..*profile::find("pi-zero-2w").unwrap()
    };
    let e = Estimate::new(&slow, &pi);
    let want = e.start + 10.0 * e.decode_max - 9.0 * period + e.draw;
    match e.playback {
        Playback::DecodeAhead { latency } => {
            assert!((latency - want).abs() < 1e-6, "{latency} {want}")
        }
        other => panic!("{other:?}"),
    }
    // A clock so slow that drawing alone misses the period.
    let crawl = Profile {
        clock_hz: 10_000_000,
        ..*h7
    };
    assert!(matches!(
        Estimate::new(&m, &crawl).playback,
        Playback::TooSlow { fps } if fps < 12.5
    ));
    // 60 ms a frame plays in real time at the model's 12.5 fps; a model of 25 fps has 40 ms.
    let mut mid = m.clone();
    let per_frame = 0.060 * h7.clock_hz as f64 * h7.cost.macs_per_cycle;
    mid.macs.frames = vec![per_frame as u64; 10];
    assert!(matches!(
        Estimate::new(&mid, h7).playback,
        Playback::RealTime { .. }
    ));
    mid.fps = 25.0;
    assert!(matches!(
        Estimate::new(&mid, h7).playback,
        Playback::DecodeAhead { .. }
    ));
}

/// The device speller once took one word only ("Gleis drei Berlin" was refused): a sentence is
/// split as `host-tools sign` splits it and each word decoded on its own in the same storage,
/// so two words cost what each costs alone, the second's start counted into its first frame.
#[test]
fn a_sentence_is_decoded_word_by_word() {
    assert_eq!(
        budget::words("Gleis drei, Berlin-Mitte."),
        ["Gleis", "drei", "Berlin", "Mitte"]
    );
    assert!(budget::words(" ,-/ ").is_empty());
    let lod = smallest_lod();
    let one = budget::measure(MODELS[0], None, "BERLIN", lod).unwrap();
    let two = budget::measure(MODELS[0], None, "BERLIN, BERLIN", lod).unwrap();
    assert_eq!(two.frames, 2 * one.frames);
    assert_eq!(two.macs.start, one.macs.start);
    let (a, b) = two.macs.frames.split_at(one.frames);
    assert_eq!(a, one.macs.frames.as_slice());
    assert_eq!(b[0], one.macs.frames[0] + one.macs.start);
    assert_eq!(&b[1..], &one.macs.frames[1..]);
    assert_eq!(two.heap_calls, 0);
    assert_eq!(two.word, "BERLIN, BERLIN");
    let e = budget::measure(MODELS[0], None, "BERLIN Gleis3", lod).unwrap_err();
    assert!(e.starts_with("decoding Gleis3 failed: "), "{e}");
    assert!(budget::measure(MODELS[0], None, " . ", lod).is_err());
}
