//! Real-world OBJ input: the third-party Cornell box with its quirks, and the
//! quirks of real exports in tests/corpus/quirks/, each loading with its
//! documented assumption and a warning that says so.

use diffusor::scene::{DEFAULT_REFLECTANCE, MAX_REFLECTANCE, WarningKind};
use diffusor::{pipeline, scene::Scene};
use glam::Vec3;
use std::f64::consts::PI;
use std::path::Path;

#[test]
fn mcguire_cornell_box_loads_repairs_and_renders() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mcguire/CornellBox-Original.obj");
    let scene = Scene::load(&path).unwrap();
    // MTL values followed by comments parse; Ke is the light's emission.
    let light = scene
        .materials
        .iter()
        .find(|m| m.name.ends_with("/light"))
        .unwrap();
    assert_eq!(light.emission.to_array(), [17.0, 12.0, 4.0]);
    let red = scene
        .materials
        .iter()
        .find(|m| m.name.ends_with("/leftWall"))
        .unwrap();
    assert_eq!(red.reflectance.to_array(), [0.63, 0.065, 0.05]);

    let r = pipeline::render(&scene, |_| true).unwrap();
    // Each block's "Bottom Face" duplicates a side face: dropped, once each, named.
    let duplicates: Vec<_> = r
        .mesh
        .warnings
        .iter()
        .filter(|w| w.contains("coincides"))
        .collect();
    assert_eq!(duplicates.len(), 2, "{:?}", r.mesh.warnings);
    assert_eq!(r.mesh.skipped_faces, 2);

    // Emitted power is exactly π·Le·A of the light quad (0.47 × 0.38 units, in
    // the file's own units).
    let light_patch = r
        .mesh
        .patches
        .iter()
        .find(|p| p.emission.x > 0.0)
        .expect("one emitter");
    let expected = PI * 12.0 * light_patch.area as f64;
    let got = r.solution.stats.emitted_power[1];
    assert!((got - expected).abs() < 1e-9 * expected);
    assert!(
        (light_patch.area - 0.47 * 0.38).abs() < 1e-4,
        "{}",
        light_patch.area
    );

    assert!(r.image.pixels.iter().all(|p| p.is_finite()));
    assert!(r.metering.scale.is_finite());
    assert!(r.image.covered > r.image.pixels.len() / 2);
}

/// A file of tests/corpus/quirks/.
fn quirk(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus/quirks")
        .join(name)
}

/// How many warnings of each kind a scene's import made, in kind order.
fn warning_counts(scene: &Scene) -> Vec<(WarningKind, usize)> {
    let mut counts: Vec<(WarningKind, usize)> = Vec::new();
    for w in &scene.warnings {
        match counts.iter_mut().find(|(k, _)| *k == w.kind) {
            Some((_, n)) => *n += 1,
            None => counts.push((w.kind, 1)),
        }
    }
    counts.sort();
    counts
}

fn material<'a>(scene: &'a Scene, suffix: &str) -> &'a diffusor::scene::Material {
    scene
        .materials
        .iter()
        .find(|m| m.name.ends_with(suffix))
        .unwrap_or_else(|| panic!("no material '…{suffix}' in {:?}", scene.materials))
}

fn faces(scene: &Scene) -> usize {
    scene.objects.iter().map(|o| o.faces.len()).sum()
}

/// Each quirk of real exports loads with the documented assumption, and the
/// warnings say which (kind and count).
#[test]
fn every_quirk_loads_with_its_documented_assumption() {
    use WarningKind::*;
    let grey = Vec3::splat(DEFAULT_REFLECTANCE);
    for (file, expected) in [
        ("no-usemtl.obj", vec![(NoMaterial, 1)]),
        ("unknown-usemtl.obj", vec![(UnknownMaterial, 1)]),
        (
            "missing-mtl.obj",
            vec![(MissingMtl, 1), (UnknownMaterial, 1)],
        ),
        ("bad-kd.obj", vec![(ReflectanceClamped, 1)]),
        ("kd-one.obj", vec![(ReflectanceClamped, 1)]),
        // Three lines of the OBJ, two of the MTL.
        ("latin1.obj", vec![(NotUtf8, 5)]),
        ("strtod-numbers.obj", vec![]),
        ("mtllib-after-g.obj", vec![]),
        ("no-final-newline.obj", vec![]),
        ("long-lines.obj", vec![]),
        ("vertex-colours.obj", vec![]),
        ("points-lines-faces.obj", vec![(NotSurfaces, 4)]),
        ("tabs-crlf.obj", vec![]),
        ("two-mtl-files.obj", vec![]),
        (
            "many-warnings.obj",
            vec![(UnknownMaterial, 400), (NoMaterial, 1)],
        ),
    ] {
        let scene = Scene::load(&quirk(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        let mut expected = expected;
        // A model in which no face's material emits is lit by the white sky,
        // and says so once (`real_models_load_and_a_model_without_light_…`).
        let emits = scene
            .objects
            .iter()
            .flat_map(|o| &o.faces)
            .any(|f| scene.materials[f.material].is_emitter());
        if !emits {
            expected.push((NoLight, 1));
        }
        assert_eq!(scene.sky.is_some(), !emits, "{file}");
        expected.sort();
        assert_eq!(
            warning_counts(&scene),
            expected,
            "{file}: {:#?}",
            scene.warnings
        );
        assert!(faces(&scene) > 0, "{file}");
    }

    // What was assumed is what the warnings say.
    let s = Scene::load(&quirk("no-usemtl.obj")).unwrap();
    assert_eq!(material(&s, "(default grey)").reflectance, grey);
    assert_eq!(
        s.warnings[0].line,
        Some(5),
        "the first face without a material"
    );
    let s = Scene::load(&quirk("missing-mtl.obj")).unwrap();
    assert_eq!(s.warnings[0].line, Some(1), "{:?}", s.warnings);
    assert_eq!(material(&s, "(default grey)").reflectance, grey);
    let s = Scene::load(&quirk("bad-kd.obj")).unwrap();
    let m = material(&s, "/m");
    assert_eq!(m.reflectance.to_array(), [MAX_REFLECTANCE, 0.5, 0.5]);
    // The largest f32 below 1: the bit pattern just under 1.0's.
    assert_eq!(MAX_REFLECTANCE, f32::from_bits(1f32.to_bits() - 1));
    let w = &s.warnings[0];
    assert_eq!(
        (w.file.file_name().unwrap(), w.line),
        (std::ffi::OsStr::new("bad-kd.mtl"), Some(1)),
        "the clamp names the MTL's newmtl line"
    );
    let s = Scene::load(&quirk("latin1.obj")).unwrap();
    assert_eq!(material(&s, "/café").reflectance, Vec3::splat(0.4));
    assert!(s.objects.iter().any(|o| o.name.ends_with("/café")));
    // 2.e+1 = 20, 0x1.4p4 = 20, 0x1P1 = 2, +2. = 2: exact in binary.
    let (lo, hi) = Scene::load(&quirk("strtod-numbers.obj")).unwrap().bounds();
    assert_eq!((lo, hi), (Vec3::ZERO, Vec3::new(20.0, 2.0, 0.0)));
    let s = Scene::load(&quirk("mtllib-after-g.obj")).unwrap();
    assert_eq!(material(&s, "/white paint").reflectance, Vec3::splat(0.8));
    assert_eq!(
        material(&s, "/warm light").emission,
        Vec3::new(10.0, 8.0, 6.0)
    );
    let s = Scene::load(&quirk("long-lines.obj")).unwrap();
    assert_eq!(s.objects[0].faces[0].vertices.len(), 500);
    let s = Scene::load(&quirk("tabs-crlf.obj")).unwrap();
    // `Kd 0.25` alone: the MTL specification's g = b = r.
    assert_eq!(material(&s, "/grey one").reflectance, Vec3::splat(0.25));
    assert_eq!(s.objects[0].faces[0].vertices[1], Vec3::X);
    let s = Scene::load(&quirk("two-mtl-files.obj")).unwrap();
    assert_eq!(material(&s, "/a").reflectance, Vec3::splat(0.2));
    assert_eq!(material(&s, "/b").reflectance, Vec3::splat(0.6));
    let s = Scene::load(&quirk("points-lines-faces.obj")).unwrap();
    assert_eq!(faces(&s), 1);
}

/// The bundled and the shared third-party Cornell box load without an
/// assumption, and a bare model without emitters renders under the white sky,
/// saying so on stderr; `--strict` refuses that assumption.
#[test]
fn real_models_load_and_a_model_without_light_renders_under_the_white_sky() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for path in [
        root.join("scenes/mcguire/CornellBox-Original.obj"),
        Path::new("/work/shared/data/mcguire-cornell-box/CornellBox-Original.obj").to_owned(),
    ] {
        if !path.exists() {
            continue;
        }
        let scene = Scene::load(&path).unwrap();
        assert!(
            scene.warnings.is_empty(),
            "{}: {:?}",
            path.display(),
            scene.warnings
        );
    }
    let bare = root.join("tests/corpus/quirks/no-emitter.obj");
    let info = run(&["info".as_ref(), bare.as_os_str()]);
    assert_eq!(info.status.code(), Some(0), "{}", stderr(&info));
    let png = std::env::temp_dir().join(format!("diffusor-noemit-{}.png", std::process::id()));
    let render = run(&[
        "render".as_ref(),
        bare.as_os_str(),
        "-o".as_ref(),
        png.as_os_str(),
    ]);
    assert_eq!(render.status.code(), Some(0), "{}", stderr(&render));
    let warned = stderr(&render);
    assert!(
        warned.contains("nothing in the model emits light")
            && warned.contains("uniform white sky")
            && warned.contains("Uniform((1, 1, 1))"),
        "{warned}"
    );
    assert_eq!(
        warned.matches("white sky").count(),
        1,
        "one warning: {warned}"
    );
    assert!(png.exists());
    std::fs::remove_file(&png).unwrap();
    let strict = run(&[
        "render".as_ref(),
        "--strict".as_ref(),
        bare.as_os_str(),
        "-o".as_ref(),
        png.as_os_str(),
    ]);
    assert_eq!(strict.status.code(), Some(1));
    let refused = stderr(&strict);
    assert!(
        refused.contains("no-emitter.obj")
            && refused.contains("--strict")
            && refused.contains("white sky"),
        "{refused}"
    );
    assert!(!png.exists());
}

fn run(args: &[&std::ffi::OsStr]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_diffusor"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// 402 assumptions print as three summary lines; `-v` lists each; `--strict`
/// refuses the first with its file and line.
#[test]
fn warnings_are_summarised_listed_with_v_and_refused_with_strict() {
    let file = quirk("many-warnings.obj");
    let lines = |out: &std::process::Output| {
        stderr(out)
            .lines()
            .filter(|l| l.starts_with("warning: "))
            .count()
    };
    let normal = run(&["info".as_ref(), file.as_os_str()]);
    assert_eq!(normal.status.code(), Some(0), "{}", stderr(&normal));
    // One line per kind (its 400 unknown names, its faces before any
    // `usemtl`, and that nothing in it emits), plus the hint that -v lists them.
    assert_eq!(lines(&normal), 4, "{}", stderr(&normal));
    assert!(
        stderr(&normal).contains("400 `usemtl` names no MTL defines (first at line 1204"),
        "{}",
        stderr(&normal)
    );
    let verbose = run(&["info".as_ref(), file.as_os_str(), "-v".as_ref()]);
    assert_eq!(lines(&verbose), 402, "{}", stderr(&verbose));
    let strict = run(&["info".as_ref(), file.as_os_str(), "--strict".as_ref()]);
    assert_eq!(strict.status.code(), Some(1));
    let first = stderr(&strict).lines().next().unwrap_or("").to_owned();
    assert!(
        first.starts_with("error: ")
            && first.contains("many-warnings.obj:4: 300 faces before any `usemtl`")
            && first.ends_with("(and 401 more warnings)"),
        "{first}"
    );
    // A clean file passes --strict.
    let clean = quirk("mtllib-after-g.obj");
    let ok = run(&["info".as_ref(), clean.as_os_str(), "--strict".as_ref()]);
    assert_eq!(ok.status.code(), Some(0), "{}", stderr(&ok));
}

/// A quirky model renders end to end: its default-grey and clamped faces
/// take part in the solve.
#[test]
fn a_quirky_model_renders() {
    let png = std::env::temp_dir().join(format!("diffusor-quirk-{}.png", std::process::id()));
    let out = run(&[
        "render".as_ref(),
        quirk("kd-one.obj").as_os_str(),
        "-o".as_ref(),
        png.as_os_str(),
        "--element-size".as_ref(),
        "0.25".as_ref(),
        "-q".as_ref(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(png.exists());
    let _ = std::fs::remove_file(&png);
}
