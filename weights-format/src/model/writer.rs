//! The writer (`std`): an owned [`ModelFile`] that encodes itself and checks its own output by
//! parsing it.

use super::*;

/// An owned tensor for [`ModelFile`].
#[derive(Debug, Clone, PartialEq)]
pub struct TensorData {
    /// Unique name (the decoder's naming contract).
    pub name: String,
    /// Element type of `data`.
    pub dtype: DType,
    /// Dimensions, outermost (output channel) first.
    pub shape: Vec<u32>,
    /// Per-output-channel scales (`I8`, `I32`); empty for `F32`.
    pub scales: Vec<f32>,
    /// Static activation input scale (0 when not quantised).
    pub input_scale: f32,
    /// Little-endian element bytes.
    pub data: Vec<u8>,
}

impl TensorData {
    /// An f32 tensor.
    pub fn f32(name: &str, shape: &[u32], values: &[f32]) -> Self {
        Self {
            name: name.into(),
            dtype: DType::F32,
            shape: shape.into(),
            scales: Vec::new(),
            input_scale: 0.0,
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }
    /// An int8 weight with per-output-channel `scales` and the static `input_scale`.
    pub fn i8(name: &str, shape: &[u32], values: &[i8], scales: &[f32], input_scale: f32) -> Self {
        Self {
            name: name.into(),
            dtype: DType::I8,
            shape: shape.into(),
            scales: scales.into(),
            input_scale,
            data: values.iter().map(|&v| v as u8).collect(),
        }
    }
    /// An i32 tensor (accumulator-domain bias) with per-output-channel `scales`.
    pub fn i32(name: &str, shape: &[u32], values: &[i32], scales: &[f32]) -> Self {
        Self {
            name: name.into(),
            dtype: DType::I32,
            shape: shape.into(),
            scales: scales.into(),
            input_scale: 0.0,
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }
}

/// An owned model, written with [`to_bytes`](Self::to_bytes).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFile {
    /// Hyper-parameters.
    pub config: ModelConfig,
    /// Glosses in id order.
    pub vocab: Vec<String>,
    /// Undirected skeleton edges.
    pub edges: Vec<(u8, u8)>,
    /// `joints × pe_k` values, row-major by joint.
    pub laplacian_pe: Vec<f32>,
    /// Tensors in any order (written sorted by name).
    pub tensors: Vec<TensorData>,
}

fn bounded<T, const N: usize>(
    items: impl ExactSizeIterator<Item = T>,
) -> Result<heapless::Vec<T, N>, Error> {
    let needed = items.len();
    let mut v = heapless::Vec::new();
    for item in items {
        v.push(item)
            .map_err(|_| Error::CapacityExceeded { needed, max: N })?;
    }
    Ok(v)
}

fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

impl ModelFile {
    /// Encodes the file, then parses the result so that a file the reader would reject is never
    /// returned (the error says why).
    pub fn to_bytes(&self) -> Result<Vec<u8>, Error> {
        let pe = le_bytes(&self.laplacian_pe);
        let mut order: Vec<&TensorData> = self.tensors.iter().collect();
        order.sort_by(|a, b| a.name.as_bytes().cmp(b.name.as_bytes()));
        let scales: Vec<Vec<u8>> = order.iter().map(|t| le_bytes(&t.scales)).collect();
        let mut entries = Vec::with_capacity(order.len());
        for (t, s) in order.iter().zip(&scales) {
            entries.push(Entry {
                name: &t.name,
                dtype: t.dtype,
                shape: bounded(t.shape.iter().copied())?,
                scales: s,
                input_scale: t.input_scale,
                data: &t.data,
            });
        }
        let payload = Payload {
            config: self.config,
            vocab: bounded(self.vocab.iter().map(String::as_str))?,
            edges: bounded(self.edges.iter().copied())?,
            laplacian_pe: Bytes(Some(&pe)),
            tensors: bounded(entries.into_iter())?,
        };
        let bytes = postcard::to_stdvec(&payload)?;
        if u32::try_from(bytes.len()).is_err() {
            return Err(Error::CapacityExceeded {
                needed: bytes.len(),
                max: u32::MAX as usize,
            });
        }
        let file = envelope::seal(MAGIC, VERSION, &bytes);
        ModelView::parse(&file)?;
        Ok(file)
    }

    /// A small, complete, valid model: 5 joints, 4 glosses, 4 tensors of every dtype. For tests,
    /// fuzz seeds and smoke checks; the values are arbitrary fixed patterns, not trained weights.
    pub fn sample() -> Self {
        let w1: Vec<i8> = (0..16 * 8).map(|i| ((i * 37) % 255 - 127) as i8).collect();
        let w1_scales: Vec<f32> = (0..16).map(|c| 0.01 * (1 + c) as f32).collect();
        let b1: Vec<i32> = (0..16).map(|c| c * 1000 - 8000).collect();
        let b1_scales: Vec<f32> = w1_scales.iter().map(|s| s * 0.05).collect();
        let embed: Vec<i8> = (0..4 * 8).map(|i| (i * 8 - 128) as i8).collect();
        let gamma: Vec<f32> = (0..8).map(|i| 1.0 - 0.0625 * i as f32).collect();
        Self {
            config: ModelConfig {
                variant: DecoderVariant::StGsaGcn,
                graph: GraphKind::CM,
                norm: NormPlacement::Pre,
                d_model: 8,
                heads: 2,
                encoder_layers: 1,
                decoder_layers: 1,
                ffn_dim: 16,
                vocab_size: 4,
                joints: 5,
                pe_k: 2,
                max_glosses: 8,
                max_frames: 32,
                window: 16,
                fps: 25.0,
                layer_norm_eps: 1e-5,
                counter_stop: 1.0,
            },
            vocab: ["HALLO", "MORGEN", "REGEN", "WETTER"]
                .map(String::from)
                .into(),
            edges: vec![(0, 1), (1, 2), (1, 3), (3, 4)],
            laplacian_pe: (0..10).map(|i| i as f32 * 0.125 - 0.5).collect(),
            // Deliberately not in name order: the writer sorts.
            tensors: vec![
                TensorData::i8(
                    "enc.embed",
                    &[4, 8],
                    &embed,
                    &[0.5, 0.25, 0.125, 0.0625],
                    0.0,
                ),
                TensorData::i8("dec.0.ffn.w1", &[16, 8], &w1, &w1_scales, 0.05),
                TensorData::f32("enc.ln.gamma", &[8], &gamma),
                TensorData::i32("dec.0.ffn.b1", &[16], &b1, &b1_scales),
            ],
        }
    }

    /// An owned copy of a parsed file; `to_bytes` reproduces the input exactly.
    pub fn from_view(view: &ModelView<'_>) -> Self {
        Self {
            config: *view.config(),
            vocab: view.vocab().iter().map(|g| String::from(*g)).collect(),
            edges: view.edges().to_vec(),
            laplacian_pe: view.laplacian_pe().iter().collect(),
            tensors: view
                .tensors()
                .map(|t| TensorData {
                    name: t.name().into(),
                    dtype: t.dtype(),
                    shape: t.shape().to_vec(),
                    scales: t.scales().iter().collect(),
                    input_scale: t.input_scale(),
                    data: t.data().to_vec(),
                })
                .collect(),
        }
    }
}
