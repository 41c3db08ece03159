//! What a viewer sees on every loop (issue 28): every signed text starts and ends on the one rest
//! pose, one hand signs (the right by default, whichever hand the language was recorded with), and
//! no hand point of the posed avatar enters its trunk — on every test word of every bundled model.
//!
//! The test words are the `test` splits of the corpora the bundled models were trained on, listed
//! in `tests/fixtures/test-words/` (language, word) because CI has no lexicon to rebuild them:
//! `gsg-12.5.tsv` from `data build --language gsg --words host-tools/words/de_places.txt --fps 12.5`
//! (models/default and models/stgt) and `all-12.5.tsv` from `data build --language all --words
//! 'host-tools/words/{lang}.txt' --fps 12.5` (models/multi's 25 fps corpus with its cover words has
//! the same test words: train-only words join after the split and the rate does not move it); each
//! line is a test sample's language and word as its manifest names it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use host_tools::pose::Pose;
use host_tools::rest::{self, Side, Trunk};
use host_tools::sign::{self, Joints};
use stgt_weights::ModelView;
use stgt_weights::avatar::AvatarView;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Test words per language from a fixture list.
fn test_words(list: &str) -> BTreeMap<String, Vec<String>> {
    let text = std::fs::read_to_string(root().join("tests/fixtures/test-words").join(list))
        .expect("test word list");
    let mut by = BTreeMap::<String, Vec<String>>::new();
    for line in text.lines() {
        let (lang, word) = line.split_once('\t').expect("language<TAB>word");
        by.entry(lang.to_string())
            .or_default()
            .push(word.to_string());
    }
    by
}

fn args(model: &str, text: &str, language: Option<&str>, pose: &Path) -> sign::Options {
    sign::Options {
        text: text.to_string(),
        out: None,
        gltf: None,
        lod: 0,
        model: root().join(model),
        avatar: root().join(sign::DEFAULT_AVATAR),
        language: language.map(str::to_string),
        float: None,
        pose: Some(pose.to_path_buf()),
        png_dir: None,
        speed: 1.0,
        hold: 0.0,
        rest: 0.4,
        left_handed: false,
        size: (64, 48),
        fps: 25.0,
        caption: None,
    }
}

/// The frames of a `.pose` that `sign` wrote (all 50 joints observed).
fn frames(pose: &Path) -> Vec<Joints> {
    let p = Pose::read(pose).expect("reading the signed pose");
    (0..p.frames)
        .map(|f| {
            std::array::from_fn(|j| {
                let v = p.point(f, 0, j);
                [v[0], v[1], v[2]]
            })
        })
        .collect()
}

fn close(a: &Joints, b: &Joints) -> bool {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .all(|(x, y)| (x - y).abs() < 1e-4)
}

/// Signs each test word (those the model can spell) and checks its clip: rest first and last,
/// the right hand signing and the other at rest (one-handed alphabets), and no hand point in the
/// trunk in any frame. Returns the words signed and the languages mirrored.
fn check_model(model: &str, list: &str, multi: bool) -> (usize, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(root().join(model)).unwrap();
    let view = ModelView::parse(&bytes).unwrap();
    let rest_pose = rest::rest_pose(&sign::rest_frame(&view).unwrap());
    let avatar_bytes = std::fs::read(root().join(sign::DEFAULT_AVATAR)).unwrap();
    let avatar = AvatarView::parse(&avatar_bytes).unwrap();
    let trunk = Trunk::of(&avatar).unwrap();
    let vocab: Vec<&str> = view.vocab().to_vec();
    let pose = dir.path().join("word.pose");
    let (mut signed, mut mirrored) = (0, Vec::new());
    for (lang, words) in test_words(list) {
        let language = multi.then_some(lang.as_str());
        let mut inside = Vec::new();
        // Words with a letter the model never trained on are left out, as eval leaves them out.
        for word in words
            .iter()
            .filter(|w| sign::words(w, &vocab, language).is_ok())
        {
            let what = format!("{model} {lang} {word:?}");
            let s = sign::sign(&args(model, word, language, &pose), &mut |_, _, _| {})
                .unwrap_or_else(|e| panic!("{what}: {e:#}"));
            let f = frames(&pose);
            assert!(
                close(&f[0], &rest_pose) && close(f.last().unwrap(), &rest_pose),
                "{what}: the first and last frames are not the rest pose"
            );
            assert_eq!(s.hand, "right", "{what}");
            if !s.two_handed {
                assert_eq!(rest::dominant(&f).dominant, Side::Right, "{what}");
                for (k, frame) in f.iter().enumerate() {
                    for j in stgt_core::graph::L_HAND..stgt_core::graph::R_HAND {
                        assert!(
                            (0..3).all(|c| (frame[j][c] - rest_pose[j][c]).abs() < 1e-4),
                            "{what}: the idle hand leaves rest at frame {k}"
                        );
                    }
                }
            }
            if let Some((frame, joint)) = rest::hand_in_trunk(&avatar, &trunk, &f).unwrap() {
                let name = stgt_core::graph::JOINT_NAMES[joint];
                inside.push(format!("{word} (frame {frame}, {name})"));
            }
            if s.mirrored && !mirrored.contains(&lang) {
                mirrored.push(lang.clone());
            }
            signed += 1;
        }
        // Before the planar lift kept the arm's lengths (the wrist moved forward stretched the
        // forearm and the directional IK stopped short, in the chest) this was 136 of the multi
        // model's 625 words in 8 languages.
        assert!(
            inside.is_empty(),
            "{model} {lang}: {} words put a hand point inside the trunk: {inside:?}",
            inside.len()
        );
    }
    (signed, mirrored)
}

#[test]
fn the_default_model_rests_and_keeps_its_hands_out_of_the_body_on_every_test_word() {
    let (signed, mirrored) = check_model("models/default.stgt", "gsg-12.5.tsv", false);
    assert!(signed >= 70, "{signed} words");
    assert!(mirrored.is_empty());
}

#[test]
fn the_joint_token_model_rests_and_keeps_its_hands_out_of_the_body_on_every_test_word() {
    let (signed, mirrored) = check_model("models/stgt.stgt", "gsg-12.5.tsv", false);
    assert!(signed >= 70, "{signed} words");
    assert!(mirrored.is_empty());
}

#[test]
fn every_language_of_the_multi_model_signs_with_the_right_hand_from_rest_to_rest() {
    let (signed, mirrored) = check_model("models/multi.stgt", "all-12.5.tsv", true);
    assert!(signed >= 600, "{signed} words");
    // Italian (ise) is recorded with the left hand and mirrored; German and American are not.
    assert!(mirrored.contains(&"ise".to_string()), "{mirrored:?}");
    assert!(!mirrored.contains(&"gsg".to_string()) && !mirrored.contains(&"ase".to_string()));
}

#[test]
fn left_handed_mirrors_the_signing_hand() {
    let dir = tempfile::tempdir().unwrap();
    let pose = dir.path().join("b.pose");
    let mut a = args("models/default.stgt", "BERLIN", None, &pose);
    a.left_handed = true;
    let s = sign::sign(&a, &mut |_, _, _| {}).unwrap();
    assert_eq!((s.hand, s.mirrored), ("left", true));
    assert_eq!(rest::dominant(&frames(&pose)).dominant, Side::Left);
}
