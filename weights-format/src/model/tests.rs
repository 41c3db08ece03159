use super::*;
use crate::error::Decode;

fn sample_bytes() -> Vec<u8> {
    ModelFile::sample().to_bytes().unwrap()
}

/// Re-encodes the sample's payload after `edit`, with a correct CRC, so only validation can object.
fn crafted(edit: impl FnOnce(&mut Payload<'_>)) -> Result<(), Error> {
    let bytes = sample_bytes();
    let mut p = ModelView::parse(&bytes).unwrap().p;
    edit(&mut p);
    let file = envelope::seal(MAGIC, VERSION, &postcard::to_stdvec(&p).unwrap());
    ModelView::parse(&file).map(|_| ())
}

#[test]
fn sample_accessors_return_the_written_values() {
    let bytes = sample_bytes();
    let m = ModelView::parse(&bytes).unwrap();
    assert_eq!(m.config(), &ModelFile::sample().config);
    assert_eq!(m.vocab(), ["HALLO", "MORGEN", "REGEN", "WETTER"]);
    assert_eq!(m.gloss_id("REGEN"), Some(2));
    assert_eq!(m.gloss_id("regen"), None);
    assert_eq!(m.gloss(3), Some("WETTER"));
    assert_eq!(m.gloss(4), None);
    assert_eq!(m.edges(), [(0, 1), (1, 2), (1, 3), (3, 4)]);
    assert_eq!(m.laplacian_pe().len(), 10);
    // Row 4 holds elements 8 and 9: 8 * 0.125 - 0.5 and 9 * 0.125 - 0.5.
    let row: Vec<f32> = m.pe_row(4).unwrap().iter().collect();
    assert_eq!(row, [0.5, 0.625]);
    assert_eq!(m.pe_row(5), None);

    let names: Vec<&str> = m.tensors().map(|t| t.name()).collect();
    assert_eq!(
        names,
        ["dec.0.ffn.b1", "dec.0.ffn.w1", "enc.embed", "enc.ln.gamma"]
    );

    let w1 = m.tensor("dec.0.ffn.w1").unwrap();
    assert_eq!(
        (w1.dtype(), w1.shape(), w1.elements()),
        (DType::I8, &[16, 8][..], 128)
    );
    assert_eq!(w1.out_channels(), 16);
    assert_eq!(w1.input_scale(), 0.05);
    assert_eq!(w1.scales().get(15), Some(0.01 * 16.0));
    // Element 1 is (37 % 255) - 127 = -90.
    assert_eq!(w1.data()[1] as i8, -90);

    let b1 = m.tensor("dec.0.ffn.b1").unwrap().i32s().unwrap();
    assert_eq!(
        (b1.get(0), b1.get(15), b1.get(16)),
        (Some(-8000), Some(7000), None)
    );
    let gamma = m.tensor("enc.ln.gamma").unwrap();
    assert_eq!(gamma.i32s(), None);
    assert!(gamma.scales().is_empty());
    assert_eq!(gamma.f32s().unwrap().get(7), Some(1.0 - 0.0625 * 7.0));
    assert_eq!(m.tensor("enc.ln.beta"), None);
}

#[test]
fn enums_encode_as_their_documented_discriminants() {
    // SPEC.md lists these bytes; serde encodes the declaration index, which `repr` pins.
    for v in DecoderVariant::ALL {
        assert_eq!(postcard::to_stdvec(&v).unwrap(), [v as u8]);
        assert_eq!(DecoderVariant::from_name(v.name()), Some(v));
    }
    for g in GraphKind::ALL {
        assert_eq!(postcard::to_stdvec(&g).unwrap(), [g as u8]);
        assert_eq!(GraphKind::from_name(g.name()), Some(g));
    }
    assert_eq!(postcard::to_stdvec(&NormPlacement::Post).unwrap(), [1]);
    assert_eq!(postcard::to_stdvec(&DType::F32).unwrap(), [2]);
    assert_eq!(DecoderVariant::from_name("stgt"), None);
}

#[test]
fn unknown_enum_discriminant_is_a_decode_error() {
    let bytes = sample_bytes();
    let payload = envelope::open(&bytes, MAGIC, VERSION).unwrap();
    // The config starts the payload and its first field is the variant.
    assert_eq!(payload[0], DecoderVariant::StGsaGcn as u8);
    let mut p = payload.to_vec();
    p[0] = 5;
    let file = envelope::seal(MAGIC, VERSION, &p);
    assert!(matches!(
        ModelView::parse(&file),
        Err(Error::Postcard(Decode::Invalid | Decode::BadEnum))
    ));
}

#[test]
fn non_canonical_varints_are_rejected() {
    let bytes = sample_bytes();
    let payload = envelope::open(&bytes, MAGIC, VERSION).unwrap();
    // Byte 3 is d_model = 8 as a one-byte varint; 0x88 0x00 decodes to the same value.
    assert_eq!(&payload[..4], [4, 1, 0, 8]);
    let mut p = payload[..3].to_vec();
    p.extend([0x88, 0x00]);
    p.extend(&payload[4..]);
    let file = envelope::seal(MAGIC, VERSION, &p);
    assert_eq!(
        ModelView::parse(&file),
        Err(Error::Postcard(Decode::NonCanonical))
    );
}

#[test]
fn trailing_payload_bytes_are_rejected() {
    let bytes = sample_bytes();
    let mut p = envelope::open(&bytes, MAGIC, VERSION).unwrap().to_vec();
    p.push(0);
    let file = envelope::seal(MAGIC, VERSION, &p);
    assert_eq!(
        ModelView::parse(&file),
        Err(Error::TrailingBytes {
            offset: file.len() - 1,
            extra: 1
        })
    );
}

#[test]
fn config_ranges_are_enforced() {
    let check = |edit: fn(&mut ModelConfig), field: &str| {
        let r = crafted(|p| edit(&mut p.config));
        assert!(
            matches!(r, Err(Error::OutOfRange { field: f, .. }) if f.starts_with(field)),
            "{field}: {r:?}"
        );
    };
    check(|c| c.d_model = 0, "d_model");
    check(|c| c.d_model = MAX_D_MODEL + 1, "d_model");
    check(|c| c.d_model = 9, "d_model (must be a multiple");
    check(|c| c.heads = 0, "heads");
    check(|c| c.encoder_layers = 0, "encoder_layers");
    check(|c| c.decoder_layers = MAX_LAYERS + 1, "decoder_layers");
    check(|c| c.ffn_dim = 0, "ffn_dim");
    check(|c| c.joints = MAX_JOINTS + 1, "joints");
    check(|c| c.pe_k = 5, "pe_k");
    check(|c| c.max_frames = 0, "max_frames");
    check(|c| c.window = 33, "window");
    check(|c| c.max_glosses = MAX_GLOSSES + 1, "max_glosses");
    // vocab_size is checked against the table, and its range before that.
    assert!(matches!(
        crafted(|p| p.config.vocab_size = 0),
        Err(Error::OutOfRange {
            field: "vocab_size",
            value: 0
        })
    ));
    assert!(matches!(
        crafted(|p| p.config.layer_norm_eps = f32::NAN),
        Err(Error::NonFinite {
            what: "layer_norm_eps",
            ..
        })
    ));
    assert!(matches!(
        crafted(|p| p.config.counter_stop = 1.5),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        crafted(|p| p.config.counter_stop = 0.0),
        Err(Error::NonFinite { .. })
    ));
    for fps in [0.0, 0.5, 120.5, f32::NAN, f32::INFINITY] {
        assert!(
            matches!(
                crafted(|p| p.config.fps = fps),
                Err(Error::NonFinite { what, .. }) if what.starts_with("fps")
            ),
            "fps {fps}"
        );
    }
    // A frame rate that is not whole is kept exactly: 12.5 fps is not 13.
    let bytes = sample_bytes();
    let mut p = ModelView::parse(&bytes).unwrap().p;
    p.config.fps = 12.5;
    let file = envelope::seal(MAGIC, VERSION, &postcard::to_stdvec(&p).unwrap());
    assert_eq!(ModelView::parse(&file).unwrap().config().fps, 12.5);
}

#[test]
fn vocabulary_edges_and_pe_are_validated() {
    assert_eq!(
        crafted(|p| p.config.vocab_size = 5),
        Err(Error::Shape {
            what: "vocabulary entries",
            index: 0,
            expected: 5,
            actual: 4
        })
    );
    assert_eq!(
        crafted(|p| p.vocab[3] = "HALLO"),
        Err(Error::Duplicate {
            what: "gloss",
            index: 3
        })
    );
    assert!(matches!(
        crafted(|p| p.vocab[0] = ""),
        Err(Error::Shape {
            index: 0,
            actual: 0,
            ..
        })
    ));
    assert!(matches!(
        crafted(|p| p.edges[2] = (1, 5)),
        Err(Error::OutOfRange { value: 5, .. })
    ));
    assert!(matches!(
        crafted(|p| p.edges[2] = (3, 3)),
        Err(Error::OutOfRange {
            field: "edge (self-loop)",
            value: 3
        })
    ));
    assert_eq!(
        crafted(|p| p.edges[3] = (2, 1)),
        Err(Error::Duplicate {
            what: "edge",
            index: 3
        })
    );
    assert!(matches!(
        crafted(|p| p.laplacian_pe = Bytes(Some(&p.laplacian_pe.get()[..36]))),
        Err(Error::Shape {
            expected: 40,
            actual: 36,
            ..
        })
    ));
    let nan = f32::NAN.to_le_bytes().repeat(10).leak();
    assert!(matches!(
        crafted(|p| p.laplacian_pe = Bytes(Some(nan))),
        Err(Error::NonFinite {
            what: "laplacian_pe",
            ..
        })
    ));
}

#[test]
fn tensor_table_is_validated() {
    // Tensor 1 is dec.0.ffn.w1 (I8 [16, 8]); tensor 3 is enc.ln.gamma (F32 [8]).
    assert_eq!(
        crafted(|p| p.tensors[1].data = &p.tensors[1].data[..127]),
        Err(Error::Shape {
            what: "tensor data bytes (product of shape * dtype size)",
            index: 1,
            expected: 128,
            actual: 127
        })
    );
    assert!(matches!(
        crafted(|p| p.tensors[1].shape[1] = 9),
        Err(Error::Shape {
            index: 1,
            expected: 144,
            actual: 128,
            ..
        })
    ));
    assert!(matches!(
        crafted(|p| p.tensors[1].shape[1] = 0),
        Err(Error::Shape {
            what: "tensor dimension (must be >= 1)",
            index: 1,
            ..
        })
    ));
    assert!(matches!(
        crafted(|p| p.tensors[1].shape.clear()),
        Err(Error::Shape {
            what: "tensor rank (1..=4)",
            ..
        })
    ));
    // Overflowing products saturate and are then a length mismatch, never a wrap-around.
    assert!(matches!(
        crafted(|p| {
            p.tensors[1].shape.clear();
            p.tensors[1].shape.extend([u32::MAX; 4]);
        }),
        Err(Error::Shape {
            index: 1,
            expected: usize::MAX,
            ..
        })
    ));
    assert!(matches!(
        crafted(|p| p.tensors[1].scales = &p.tensors[1].scales[..60]),
        Err(Error::Shape {
            index: 1,
            expected: 64,
            actual: 60,
            ..
        })
    ));
    assert!(matches!(
        crafted(|p| p.tensors[3].scales = p.tensors[1].scales),
        Err(Error::Shape {
            index: 3,
            expected: 0,
            actual: 64,
            ..
        })
    ));
    let zero_scales = 0f32.to_le_bytes().repeat(16).leak();
    assert_eq!(
        crafted(|p| p.tensors[1].scales = zero_scales),
        Err(Error::NonFinite {
            what: "tensor scale",
            index: 1
        })
    );
    assert_eq!(
        crafted(|p| p.tensors[1].input_scale = -1.0),
        Err(Error::NonFinite {
            what: "tensor input_scale",
            index: 1
        })
    );
    let inf = f32::INFINITY.to_le_bytes().repeat(8).leak();
    assert_eq!(
        crafted(|p| p.tensors[3].data = inf),
        Err(Error::NonFinite {
            what: "tensor f32 data",
            index: 3
        })
    );
    assert_eq!(
        crafted(|p| p.tensors[2].name = "dec.0.ffn.w1"),
        Err(Error::Duplicate {
            what: "tensor name (table must be strictly sorted)",
            index: 2
        })
    );
    assert_eq!(
        crafted(|p| p.tensors.swap(0, 1)),
        Err(Error::Duplicate {
            what: "tensor name (table must be strictly sorted)",
            index: 1
        })
    );
    assert!(matches!(
        crafted(|p| p.tensors[0].name = ""),
        Err(Error::Shape { index: 0, .. })
    ));
}

#[test]
fn f32_and_i32_views_read_unaligned_little_endian() {
    let mut bytes = vec![0xAA];
    bytes.extend(1.5f32.to_le_bytes());
    bytes.extend((-2f32).to_le_bytes());
    let v = F32Le::new(&bytes[1..]).unwrap();
    assert_eq!(v.iter().collect::<Vec<_>>(), [1.5, -2.0]);
    assert_eq!((v.len(), v.get(1), v.get(2)), (2, Some(-2.0), None));
    assert_eq!(F32Le::new(&bytes[..3]), None);
    let i = I32Le::new(&[0xFF, 0xFF, 0xFF, 0xFF, 1, 0, 0, 0]).unwrap();
    assert_eq!(i.iter().collect::<Vec<_>>(), [-1, 1]);
    assert_eq!(i.get(usize::MAX), None);
}
