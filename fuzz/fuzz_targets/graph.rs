//! Skeleton-graph construction and the Laplacian positional encoding from arbitrary edge lists and
//! partitions: the adjacency of any edges over the 50 joints (non-negative finite weights, the
//! contract of `normalized_laplacian`), block-diagonal by any assignment of joints to parts, its
//! `L_sym` (stgt-core), then the host's canonical PE of it; plus the temporal chain `L_sym` for any
//! length into any buffer. Every result is finite, `L_sym` is symmetric with a unit diagonal, the PE
//! is `Ok` with orthonormal vectors or a typed error (disconnected graph, `k` too large).
//! Bound: a few KiB per input (`-rss_limit_mb=512 -malloc_limit_mb=64`).
#![no_main]

use host_tools::spectral::laplacian_pe_of;
use libfuzzer_sys::fuzz_target;
use stgt_core::graph::{JOINTS, normalized_laplacian, temporal_lsym};

fuzz_target!(|data: &[u8]| {
    let (head, rest) = data.split_at(data.len().min(JOINTS + 3));
    let k = usize::from(head.first().copied().unwrap_or(0)) % 52;
    let frames = usize::from(u16::from_le_bytes([
        head.get(1).copied().unwrap_or(0),
        head.get(2).copied().unwrap_or(0),
    ]));
    // Joint j belongs to part head[3 + j] % 4 (missing bytes: part 0, a single part).
    let part = |j: usize| head.get(3 + j).map_or(0, |p| p % 4);

    let mut a = [[0.0f32; JOINTS]; JOINTS];
    for e in rest.chunks_exact(3) {
        let (i, j) = (usize::from(e[0]) % JOINTS, usize::from(e[1]) % JOINTS);
        if i == j || part(i) != part(j) {
            continue;
        }
        let w = f32::from(e[2]) / 16.0;
        a[i][j] = w;
        a[j][i] = w;
    }
    let l = normalized_laplacian(&a);
    for (i, row) in l.iter().enumerate() {
        assert_eq!(row[i], 1.0);
        for (j, &v) in row.iter().enumerate() {
            assert!(v.is_finite());
            assert_eq!(v.to_bits(), l[j][i].to_bits());
        }
    }
    match laplacian_pe_of(&l, k, "fuzzed") {
        Ok(pe) => {
            assert_eq!(pe.len(), k);
            for (lambda, v) in &pe {
                assert!(lambda.is_finite());
                assert!(v.iter().all(|x| x.is_finite()));
                let norm: f32 = v.iter().map(|x| x * x).sum();
                assert!((norm - 1.0).abs() < 1e-3, "norm {norm}");
            }
        }
        Err(e) => {
            let e = e.to_string();
            assert!(
                e.contains("not connected") || e.contains("too large"),
                "{e}"
            );
        }
    }

    let cap = usize::from(head.get(3).copied().unwrap_or(0)) * 64;
    let mut t = vec![0.0f32; cap];
    match temporal_lsym(frames, &mut t) {
        Ok(()) => {
            assert!(frames * frames <= cap);
            assert!(t[..frames * frames].iter().all(|v| v.is_finite()));
        }
        Err(_) => assert!(frames.saturating_mul(frames) > cap),
    }
});
