//! Fused row-wise kernels with hand-written backward passes: softmax and LayerNorm's normalisation.
//!
//! candle's fused `softmax_last_dim` and `layer_norm` have no backward pass, and the differentiable
//! compositions take five to ten full passes over the largest tensors of the model (the attention
//! logits), forward and again backward (docs/DESIGN.md §10: this is where the time goes). Each
//! kernel here is one pass forward and one pass backward over contiguous f32 rows, in a fixed order
//! (deterministic).

use candle_core::{CpuStorage, CustomOp1, CustomOp2, CustomOp3, Layout, Result, Shape, Tensor};

/// LayerNorm's ε, PyTorch's default.
pub const LN_EPS: f32 = 1e-5;

fn rows<'a>(s: &'a CpuStorage, l: &Layout, op: &str) -> Result<(&'a [f32], usize)> {
    let CpuStorage::F32(v) = s else {
        candle_core::bail!("{op}: f32 only")
    };
    let Some((a, b)) = l.contiguous_offsets() else {
        candle_core::bail!("{op}: contiguous input only")
    };
    let n = l.dims().last().copied().unwrap_or(1).max(1);
    Ok((&v[a..b], n))
}

struct Softmax;
struct SoftmaxAdd;
struct SoftmaxGrad;
struct Normalize;
struct NormalizeGrad;

impl CustomOp1 for Softmax {
    fn name(&self) -> &'static str {
        "stgt-softmax"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, n) = rows(s, l, self.name())?;
        let mut y = vec![0f32; x.len()];
        for (xr, yr) in x.chunks_exact(n).zip(y.chunks_exact_mut(n)) {
            let m = xr.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b));
            let mut sum = 0f32;
            for (o, &v) in yr.iter_mut().zip(xr) {
                *o = (v - m).exp();
                sum += *o;
            }
            let inv = 1.0 / sum;
            yr.iter_mut().for_each(|o| *o *= inv);
        }
        Ok((CpuStorage::F32(y), l.shape().clone()))
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(
            res.apply_op2_no_bwd(&grad.contiguous()?, &SoftmaxGrad)?,
        ))
    }
}

impl CustomOp2 for SoftmaxAdd {
    fn name(&self) -> &'static str {
        "stgt-softmax-add"
    }

    /// `softmax(x + a)` per row; `a` broadcasts (size-1 dims) to `x`, both 4-D and contiguous.
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (x, n) = rows(s1, l1, self.name())?;
        let (a, _) = rows(s2, l2, self.name())?;
        let (xd, ad) = (l1.dims(), l2.dims());
        if xd.len() != 4 || ad.len() != 4 || xd.iter().zip(ad).any(|(&x, &a)| a != x && a != 1) {
            candle_core::bail!("{}: cannot broadcast {ad:?} to {xd:?}", self.name());
        }
        // Strides of `a` seen through the broadcast (0 along size-1 dims).
        let mut st = [0usize; 4];
        let mut acc = 1;
        for k in (0..4).rev() {
            st[k] = if ad[k] == 1 { 0 } else { acc };
            acc *= ad[k];
        }
        let mut y = vec![0f32; x.len()];
        for (r, (xr, yr)) in x.chunks_exact(n).zip(y.chunks_exact_mut(n)).enumerate() {
            let (i2, rest) = (r % xd[2], r / xd[2]);
            let (i1, i0) = (rest % xd[1], rest / xd[1]);
            let base = i0 * st[0] + i1 * st[1] + i2 * st[2];
            let mut m = f32::NEG_INFINITY;
            for (c, (o, &v)) in yr.iter_mut().zip(xr).enumerate() {
                *o = v + a[base + c * st[3]];
                m = m.max(*o);
            }
            let mut sum = 0f32;
            for o in yr.iter_mut() {
                *o = (*o - m).exp();
                sum += *o;
            }
            let inv = 1.0 / sum;
            yr.iter_mut().for_each(|o| *o *= inv);
        }
        Ok((CpuStorage::F32(y), l1.shape().clone()))
    }

    fn bwd(
        &self,
        _x: &Tensor,
        a: &Tensor,
        res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let dx = res.apply_op2_no_bwd(&grad.contiguous()?, &SoftmaxGrad)?;
        let da = if a.track_op() {
            let dims: Vec<usize> = (0..4)
                .filter(|&k| a.dims()[k] == 1 && dx.dims()[k] != 1)
                .collect();
            Some(if dims.is_empty() {
                dx.clone()
            } else {
                dx.sum_keepdim(dims)?
            })
        } else {
            None
        };
        Ok((Some(dx), da))
    }
}

impl CustomOp2 for SoftmaxGrad {
    fn name(&self) -> &'static str {
        "stgt-softmax-grad"
    }

    /// `dx = y ⊙ (g − Σ g⊙y)` per row.
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (y, n) = rows(s1, l1, self.name())?;
        let (g, _) = rows(s2, l2, self.name())?;
        let mut dx = vec![0f32; y.len()];
        for ((yr, gr), dr) in y
            .chunks_exact(n)
            .zip(g.chunks_exact(n))
            .zip(dx.chunks_exact_mut(n))
        {
            let dot: f32 = yr.iter().zip(gr).map(|(a, b)| a * b).sum();
            for ((d, &a), &b) in dr.iter_mut().zip(yr).zip(gr) {
                *d = a * (b - dot);
            }
        }
        Ok((CpuStorage::F32(dx), l1.shape().clone()))
    }
}

impl CustomOp1 for Normalize {
    fn name(&self) -> &'static str {
        "stgt-normalize"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let (x, n) = rows(s, l, self.name())?;
        let mut y = vec![0f32; x.len()];
        for (xr, yr) in x.chunks_exact(n).zip(y.chunks_exact_mut(n)) {
            let (mean, inv) = moments(xr);
            for (o, &v) in yr.iter_mut().zip(xr) {
                *o = (v - mean) * inv;
            }
        }
        Ok((CpuStorage::F32(y), l.shape().clone()))
    }

    fn bwd(&self, arg: &Tensor, res: &Tensor, grad: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(arg.apply_op3_no_bwd(
            res,
            &grad.contiguous()?,
            &NormalizeGrad,
        )?))
    }
}

/// Row mean and `1/√(var + ε)` (biased variance, as LayerNorm).
fn moments(x: &[f32]) -> (f32, f32) {
    let n = x.len() as f32;
    let mean = x.iter().sum::<f32>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    (mean, 1.0 / (var + LN_EPS).sqrt())
}

impl CustomOp3 for NormalizeGrad {
    fn name(&self) -> &'static str {
        "stgt-normalize-grad"
    }

    /// `dx = (g − mean(g) − x̂ · mean(g ⊙ x̂)) / σ` per row.
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (x, n) = rows(s1, l1, self.name())?;
        let (xh, _) = rows(s2, l2, self.name())?;
        let (g, _) = rows(s3, l3, self.name())?;
        let mut dx = vec![0f32; x.len()];
        let nf = n as f32;
        for (((xr, hr), gr), dr) in x
            .chunks_exact(n)
            .zip(xh.chunks_exact(n))
            .zip(g.chunks_exact(n))
            .zip(dx.chunks_exact_mut(n))
        {
            let (_, inv) = moments(xr);
            let mg = gr.iter().sum::<f32>() / nf;
            let mgx = gr.iter().zip(hr).map(|(a, b)| a * b).sum::<f32>() / nf;
            for ((d, &gv), &h) in dr.iter_mut().zip(gr).zip(hr) {
                *d = (gv - mg - h * mgx) * inv;
            }
        }
        Ok((CpuStorage::F32(dx), l1.shape().clone()))
    }
}

/// Softmax over the last dimension.
pub fn softmax(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(Softmax)
}

/// `softmax(x + a)` over the last dimension of a 4-D `x`; `a` has rank ≤ 4 and broadcasts to `x`.
pub fn softmax_add(x: &Tensor, a: &Tensor) -> Result<Tensor> {
    let mut dims = vec![1usize; 4 - a.rank().min(4)];
    dims.extend_from_slice(a.dims());
    x.contiguous()?
        .apply_op2(&a.reshape(dims)?.contiguous()?, SoftmaxAdd)
}

/// `(x − mean) / √(var + ε)` over the last dimension.
pub fn normalize(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(Normalize)
}

#[cfg(test)]
mod tests {
    use candle_core::{D, Device, Var};

    use super::*;

    /// Fused kernels and their compositions sum in different orders.
    const TOLERANCE: f32 = 1e-5;

    fn close(a: &Tensor, b: &Tensor) -> f32 {
        (a - b)
            .unwrap()
            .abs()
            .unwrap()
            .flatten_all()
            .unwrap()
            .max(0)
            .unwrap()
            .to_scalar()
            .unwrap()
    }

    fn input() -> Var {
        let v: Vec<f32> = (0..24).map(|i| ((i * 7 % 11) as f32 - 5.0) * 0.4).collect();
        Var::from_vec(v, (2, 3, 4), &Device::Cpu).unwrap()
    }

    fn weights() -> Tensor {
        let w: Vec<f32> = (0..24).map(|i| (i % 5) as f32 - 2.0).collect();
        Tensor::from_vec(w, (2, 3, 4), &Device::Cpu).unwrap()
    }

    #[test]
    fn softmax_and_its_gradient_match_the_composition() {
        let x = input();
        let fused = softmax(x.as_tensor()).unwrap();
        let plain = candle_nn::ops::softmax(x.as_tensor(), D::Minus1).unwrap();
        assert!(close(&fused, &plain) < TOLERANCE);
        let gf = (fused * weights())
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        let gp = (plain * weights())
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        assert!(close(gf.get(&x).unwrap(), gp.get(&x).unwrap()) < TOLERANCE);
    }

    #[test]
    fn softmax_add_and_its_gradients_match_the_composition() {
        let x = Var::from_vec(
            (0..48).map(|i| ((i * 5 % 13) as f32 - 6.0) * 0.3).collect(),
            (2, 2, 3, 4),
            &Device::Cpu,
        )
        .unwrap();
        let a = Var::from_vec(
            (0..12).map(|i| (i % 4) as f32 * 0.5 - 0.7).collect(),
            (1, 1, 3, 4),
            &Device::Cpu,
        )
        .unwrap();
        let w = Tensor::from_vec(
            (0..48).map(|i| (i % 7) as f32 - 3.0).collect(),
            (2, 2, 3, 4),
            &Device::Cpu,
        )
        .unwrap();
        let fused = softmax_add(x.as_tensor(), &a.as_tensor().reshape((3, 4)).unwrap()).unwrap();
        let plain = candle_nn::ops::softmax(
            &x.as_tensor().broadcast_add(a.as_tensor()).unwrap(),
            D::Minus1,
        )
        .unwrap();
        assert!(close(&fused, &plain) < TOLERANCE);
        let gf = (fused * &w).unwrap().sum_all().unwrap().backward().unwrap();
        let gp = (plain * &w).unwrap().sum_all().unwrap().backward().unwrap();
        assert!(close(gf.get(&x).unwrap(), gp.get(&x).unwrap()) < TOLERANCE);
        assert!(close(gf.get(&a).unwrap(), gp.get(&a).unwrap()) < TOLERANCE);
    }

    #[test]
    fn normalize_and_its_gradient_match_the_composition() {
        let x = input();
        let fused = normalize(x.as_tensor()).unwrap();
        let t = x.as_tensor();
        let c = t
            .broadcast_sub(&t.mean_keepdim(D::Minus1).unwrap())
            .unwrap();
        let var = c.sqr().unwrap().mean_keepdim(D::Minus1).unwrap();
        let plain = c
            .broadcast_div(&(var + f64::from(LN_EPS)).unwrap().sqrt().unwrap())
            .unwrap();
        assert!(close(&fused, &plain) < TOLERANCE);
        let gf = (fused * weights())
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        let gp = (plain * weights())
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        assert!(close(gf.get(&x).unwrap(), gp.get(&x).unwrap()) < 1e-4);
    }
}
