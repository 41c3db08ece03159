//! Just enough Wavefront OBJ for the MakeHuman base mesh: `v` positions and `f` faces per `g` group.

use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;

/// Positions and polygons (0-based vertex indices) grouped by `g` name.
#[derive(Debug, Default)]
pub struct Obj {
    /// Vertex positions as written in the file.
    pub positions: Vec<[f32; 3]>,
    /// Polygons of each group.
    pub groups: BTreeMap<String, Vec<Vec<u32>>>,
}

impl Obj {
    /// Parse OBJ text; `name` is used in errors.
    pub fn parse(text: &str, name: &str) -> Result<Obj> {
        let mut obj = Obj::default();
        let mut group = String::from("default");
        for (n, line) in text.lines().enumerate() {
            let mut it = line.split_whitespace();
            let at = || format!("{name}:{}", n + 1);
            match it.next() {
                Some("v") => {
                    let mut p = [0.0f32; 3];
                    for c in &mut p {
                        *c = it
                            .next()
                            .and_then(|t| t.parse().ok())
                            .with_context(|| format!("{}: expected `v x y z`", at()))?;
                    }
                    obj.positions.push(p);
                }
                Some("g") => group = it.collect::<Vec<_>>().join(" "),
                Some("f") => {
                    let mut face = Vec::new();
                    for t in it {
                        // `v`, `v/vt`, `v/vt/vn` or `v//vn`; only the position index matters here.
                        let i: i64 = t
                            .split('/')
                            .next()
                            .and_then(|s| s.parse().ok())
                            .with_context(|| format!("{}: bad face index `{t}`", at()))?;
                        let i = if i < 0 {
                            obj.positions.len() as i64 + i
                        } else {
                            i - 1
                        };
                        if i < 0 {
                            bail!("{}: face index `{t}` before the first vertex", at());
                        }
                        face.push(i as u32);
                    }
                    if face.len() < 3 {
                        bail!("{}: a face needs at least 3 vertices", at());
                    }
                    obj.groups.entry(group.clone()).or_default().push(face);
                }
                _ => {}
            }
        }
        for (g, faces) in &obj.groups {
            if let Some(&i) = faces
                .iter()
                .flatten()
                .find(|&&i| i as usize >= obj.positions.len())
            {
                bail!(
                    "{name}: group `{g}` refers to vertex {} of {}",
                    i + 1,
                    obj.positions.len()
                );
            }
        }
        Ok(obj)
    }

    /// The distinct vertices used by a group's faces, sorted.
    pub fn group_vertices(&self, group: &str) -> Option<Vec<u32>> {
        let mut v: Vec<u32> = self.groups.get(group)?.iter().flatten().copied().collect();
        v.sort_unstable();
        v.dedup();
        Some(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_faces_and_index_forms() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng body\nf 1/1 2/2 3/3 4/4\ng cube\nf -1//1 -2//2 -3//3\n";
        let obj = Obj::parse(text, "t.obj").unwrap();
        assert_eq!(obj.positions.len(), 4);
        assert_eq!(obj.groups["body"], vec![vec![0, 1, 2, 3]]);
        assert_eq!(obj.groups["cube"], vec![vec![3, 2, 1]]);
        assert_eq!(obj.group_vertices("cube").unwrap(), vec![1, 2, 3]);
        assert!(Obj::parse("v 0 0 0\nf 1 2 3\n", "bad.obj").is_err());
    }
}
