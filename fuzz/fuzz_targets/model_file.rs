//! `ModelView::parse` on arbitrary bytes must return, never panic; whatever it accepts must keep
//! every promise the accessors make and re-encode to exactly the input (the format is canonical).
//!
//! Each input is parsed twice: as it is (the envelope checks), and with bytes 14.. resealed under a
//! correct header, so that mutations reach postcard and the validation instead of dying at the CRC.
#![no_main]

use libfuzzer_sys::fuzz_target;
use stgt_weights::envelope::{HEADER_LEN, seal};
use stgt_weights::{DType, ModelFile, ModelView, model};

fuzz_target!(|data: &[u8]| {
    check(data);
    let resealed = seal(
        model::MAGIC,
        model::VERSION,
        data.get(HEADER_LEN..).unwrap_or(&[]),
    );
    check(&resealed);
});

fn check(data: &[u8]) {
    let Ok(m) = ModelView::parse(data) else {
        return;
    };
    let c = *m.config();
    assert!(c.validate().is_ok());

    assert_eq!(m.vocab().len(), usize::from(c.vocab_size));
    for (i, g) in m.vocab().iter().enumerate() {
        let id = u16::try_from(i).unwrap();
        assert_eq!(m.gloss(id), Some(*g));
        assert_eq!(m.gloss_id(g), Some(id));
    }
    assert_eq!(m.gloss(c.vocab_size), None);

    for &(a, b) in m.edges() {
        assert!(a != b && a < c.joints && b < c.joints);
    }

    let pe = m.laplacian_pe();
    assert_eq!(pe.len(), usize::from(c.joints) * usize::from(c.pe_k));
    assert!(pe.iter().all(f32::is_finite));
    for j in 0..=c.joints {
        let row = m.pe_row(j).map(|r| r.len());
        assert_eq!(row, (j < c.joints).then_some(usize::from(c.pe_k)));
    }

    let mut previous: Option<&str> = None;
    for t in m.tensors() {
        assert!(previous.is_none_or(|p| p < t.name()));
        previous = Some(t.name());
        assert_eq!(m.tensor(t.name()), Some(t));

        let product: usize = t.shape().iter().map(|&d| d as usize).product();
        assert_eq!(product, t.elements());
        assert_eq!(t.elements() * t.dtype().size(), t.data().len());
        assert!(t.input_scale().is_finite() && t.input_scale() >= 0.0);
        let scales = t.scales();
        assert!(scales.iter().all(|s| s.is_finite() && s > 0.0));
        match t.dtype() {
            DType::F32 => {
                assert!(scales.is_empty());
                assert!(t.f32s().unwrap().iter().all(f32::is_finite));
            }
            DType::I32 => {
                assert_eq!(scales.len(), t.out_channels() as usize);
                assert_eq!(t.i32s().unwrap().iter().len(), t.elements());
            }
            DType::I8 => assert_eq!(scales.len(), t.out_channels() as usize),
        }
    }

    assert_eq!(ModelFile::from_view(&m).to_bytes().as_deref(), Ok(data));
}
