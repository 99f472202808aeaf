//! The library's modules import each other only along the data flow:
//! scene → mesh → ray casting → form factors → solve → refine → final gather →
//! meter → display mapping → view / export → pipeline, with the foundations
//! (errors, colour, random numbers, sampling, Lambert's polygon factor, output
//! files) beneath every stage
//! and the oracles and tools (the Monte Carlo reference, closed forms, probes,
//! error metrics, charts) above them. A stage never imports an oracle, so a bug
//! shared between the solver and what checks it cannot hide.
//!
//! Every `crate::module` path in the library's source (code, not comments) is
//! checked against the ranks below; a new top-level module must be given a rank
//! here, or this test fails.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a module may import.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Used by everything; imports only other foundations.
    Foundation,
    /// A step of the data flow; imports foundations and stages of lower or
    /// equal rank.
    Stage(u32),
    /// Independent answers to check the stages against (closed forms, the Monte
    /// Carlo reference): may import stages up to and including the ray caster
    /// (the geometry they are asked about), never the solver's estimators; no
    /// stage imports them.
    Oracle,
    /// Analysis tools over the whole pipeline (probes, error metrics, charts):
    /// may import anything; only tools import them.
    Tool,
}

/// Rank of the ray caster: the highest stage an oracle may read.
const RAY_CASTER: u32 = 3;

fn kind(module: &str) -> Option<Kind> {
    use Kind::*;
    Some(match module {
        "error" | "color" | "random" | "sampling" | "lambert" | "output_file" | "csv_columns"
        | "units" => Foundation,
        "scene" | "camera" | "camera_path" => Stage(1),
        "mesh" => Stage(2),
        "ray_caster" => Stage(RAY_CASTER),
        "form_factor" => Stage(4),
        "solve" => Stage(5),
        "refine" => Stage(6),
        "final_gather" => Stage(7),
        "meter" => Stage(8),
        "display_mapping" | "false_color" => Stage(9),
        "view" | "export" | "solution_file" | "report" => Stage(10),
        "pipeline" => Stage(11),
        "reference" | "analytic" => Oracle,
        "probe" | "error_metrics" | "chart" | "grid" => Tool,
        _ => return None,
    })
}

fn may_import(from: Kind, to: Kind) -> bool {
    use Kind::*;
    match (from, to) {
        (_, Foundation) => true,
        (Foundation, _) => false,
        (Stage(a), Stage(b)) => b <= a,
        (Stage(_), _) => false,
        (Oracle, Stage(b)) => b <= RAY_CASTER,
        (Oracle, Oracle) => true,
        (Oracle, Tool) => false,
        (Tool, _) => true,
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Source text with `//` comments removed (doc links are not imports).
fn code_of(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) if !l[..i].contains('"') => &l[..i],
            _ => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A source file without its unit tests (the `#[cfg(test)]` module, which
/// the crate's files keep at their end): tests beside the code may import the
/// oracles they check it against (`analytic`, `reference`); the code itself
/// may not, and it is the code whose imports follow the data flow.
fn without_tests(text: &str) -> &str {
    match text.find("\n#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    }
}

/// Top-level modules named by `crate::name` and `crate::{a, b::c}` paths.
fn imported_modules(code: &str) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut found = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // Top-level items of the brace group.
            let mut depth = 0;
            let mut start = 0;
            for (k, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        found.push(ident(group[start..k].trim()));
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        found.push(ident(group[start..k].trim()));
                        start = k + 1;
                    }
                    _ => {}
                }
            }
        } else {
            found.push(ident(rest));
        }
    }
    found.retain(|m| !m.is_empty() && m != "Error" && m != "Result");
    found
}

/// The top-level module a source file belongs to, e.g. `solve` for
/// `src/solve/mod.rs`; `None` for the binary's files and `lib.rs`.
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel.components().next()?.as_os_str().to_string_lossy();
    let name = first.trim_end_matches(".rs").to_string();
    match name.as_str() {
        "lib" | "main" | "commands" => None,
        _ => Some(name),
    }
}

#[test]
fn imports_follow_the_data_flow() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut violations = Vec::new();
    let mut unranked = BTreeMap::new();
    let mut checked = 0;
    for file in &files {
        let Some(module) = module_of(&src, file) else {
            continue;
        };
        let Some(from) = kind(&module) else {
            unranked.insert(module.clone(), file.clone());
            continue;
        };
        let code = code_of(without_tests(&std::fs::read_to_string(file).unwrap()));
        for target in imported_modules(&code) {
            if target == module {
                continue;
            }
            checked += 1;
            match kind(&target) {
                None => {
                    unranked.insert(target.clone(), file.clone());
                }
                Some(to) if !may_import(from, to) => violations.push(format!(
                    "{} ({module}, {from:?}) imports {target} ({to:?})",
                    file.strip_prefix(&src).unwrap().display()
                )),
                Some(_) => {}
            }
        }
    }
    assert!(
        unranked.is_empty(),
        "modules with no rank in tests/pipeline/layering.rs: {unranked:?}"
    );
    assert!(
        checked > 50,
        "only {checked} imports found: is the scan broken?"
    );
    assert!(
        violations.is_empty(),
        "imports against the data flow:\n  {}",
        violations.join("\n  ")
    );
}

#[test]
fn the_scan_finds_plain_grouped_and_inline_paths() {
    let code = code_of(
        "use crate::mesh::Mesh;\nuse crate::{solve::Solution, view::{a, b}};\n\
         let x = crate::meter::median(&mut v); // crate::chart in a comment\n",
    );
    assert_eq!(
        imported_modules(&code),
        ["mesh", "solve", "view", "meter"].map(String::from)
    );
    // The rules themselves: a stage may not reach up, nor into an oracle.
    assert!(!may_import(Kind::Stage(2), Kind::Stage(5)));
    assert!(!may_import(Kind::Stage(5), Kind::Oracle));
    assert!(!may_import(Kind::Oracle, Kind::Stage(4)));
    assert!(may_import(Kind::Tool, Kind::Oracle));
}

/// The Monte Carlo reference is independent of the solver's ray casting and
/// receiver placement (ARCHITECTURE.md, "What the oracles share with the
/// solver"): outside its unit tests (which compare the two casters) no file of
/// `src/reference/` names `ray_caster`, nor the mesh's receiver placement
/// (`evaluation_point`, `piece_of_patch_near`, `RECEIVER_`).
#[test]
fn the_reference_casts_its_own_rays_from_its_own_points() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/reference");
    let mut files = Vec::new();
    rust_files(&dir, &mut files);
    assert!(files.len() >= 2, "{files:?}");
    let mut reads_the_mesh = false;
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let code = code_of(text.split("#[cfg(test)]").next().unwrap());
        let imports = imported_modules(&code);
        assert!(
            !imports.iter().any(|m| m == "ray_caster"),
            "{} imports the ray caster",
            file.display()
        );
        for shared in ["evaluation_point", "piece_of_patch_near", "RECEIVER_"] {
            assert!(!code.contains(shared), "{} uses {shared}", file.display());
        }
        reads_the_mesh |= imports.iter().any(|m| m == "mesh");
    }
    // The scan saw the imports it should: the reference does read the mesh.
    assert!(reads_the_mesh);
}
