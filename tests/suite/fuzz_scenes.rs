//! Mutated scenes through the whole program, as child processes: the demo and repository
//! scenes and the small scenes of `../shared/corpus` (skipped when that is absent), with
//! tokens deleted, duplicated and swapped, numbers made extreme, and files truncated, from a
//! fixed seed. Whatever the scene says, the program must exit 0, 1 or 2 without a panic and
//! within its time limit, write a finite image when it exits 0 and no image otherwise.

use caustica::fuzzing::below;
use caustica::sampling::Rng;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Cases per run (split over two workers).
const CASES: usize = 480;

use crate::common::child::exe;

/// Scene files to mutate: (path, text).
fn seeds() -> Vec<(PathBuf, String)> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo.join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "pbrt"))
        .collect();
    let corpus = repo.join("../shared/corpus");
    if corpus.is_dir() {
        // Small scenes whose auxiliary files are small too (the mutants must run quickly).
        for dir in [
            "veach-mis",
            "killeroo-simple",
            "cornell-box",
            "simple",
            "veach-bidir",
        ] {
            if let Ok(rd) = std::fs::read_dir(corpus.join(dir)) {
                for e in rd.flatten() {
                    let p = e.path();
                    let small = e.metadata().is_ok_and(|m| m.len() < 40_000);
                    let name = p.to_string_lossy().to_string();
                    if small && name.ends_with(".pbrt") && !name.ends_with(".check.pbrt") {
                        files.push(p);
                    }
                }
            }
        }
    } else {
        eprintln!("../shared/corpus is absent: mutating the repository's scenes only");
    }
    files.sort();
    files
        .into_iter()
        .filter_map(|p| std::fs::read_to_string(&p).ok().map(|t| (p, t)))
        .collect()
}

/// The scene's tokens: quoted strings, brackets, comments and words, with what separates them.
fn tokens(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut chars = text.chars().peekable();
    while let Some(&c) = chars.peek() {
        let mut t = String::new();
        if c == '"' {
            t.push(chars.next().unwrap());
            for c in chars.by_ref() {
                t.push(c);
                if c == '"' {
                    break;
                }
            }
        } else if c.is_whitespace() || c == '[' || c == ']' {
            t.push(chars.next().unwrap());
        } else {
            while let Some(&c) = chars.peek() {
                if c.is_whitespace() || c == '"' || c == '[' || c == ']' {
                    break;
                }
                t.push(c);
                chars.next();
            }
        }
        out.push(t);
    }
    out
}

const EXTREME: [&str; 12] = [
    "0",
    "-1",
    "1e38",
    "-1e38",
    "3.4e38",
    "1e-38",
    "4294967296",
    "2147483647",
    "-2147483648",
    "1e300",
    "nan",
    "65536",
];

/// One to three mutations of the scene's tokens (or a truncation of its text).
fn mutate(rng: &mut Rng, text: &str) -> (String, String) {
    if below(rng, 8) == 0 {
        let cut = below(rng, text.len());
        let cut = (0..=cut)
            .rev()
            .find(|&i| text.is_char_boundary(i))
            .unwrap_or(0);
        return (text[..cut].to_string(), format!("truncated at byte {cut}"));
    }
    let mut t = tokens(text);
    let words: Vec<usize> = (0..t.len()).filter(|&i| !t[i].trim().is_empty()).collect();
    let mut what = Vec::new();
    for _ in 0..1 + below(rng, 3) {
        let i = words[below(rng, words.len())];
        // Half of the mutations change a number (the scene stays parseable), half its syntax.
        match below(rng, 6) {
            0 => {
                what.push(format!("deleted {:?}", t[i]));
                t[i] = String::new();
            }
            1 => {
                what.push(format!("duplicated {:?}", t[i]));
                t[i] = format!("{} {}", t[i], t[i]);
            }
            2 => {
                let j = words[below(rng, words.len())];
                what.push(format!("swapped {:?} and {:?}", t[i], t[j]));
                t.swap(i, j);
            }
            _ => {
                // Numbers get extreme values; so does the token after a name.
                let num = (0..t.len())
                    .skip(i)
                    .find(|&k| t[k].parse::<f64>().is_ok())
                    .unwrap_or(i);
                let v = EXTREME[below(rng, EXTREME.len())];
                what.push(format!("{:?} -> {v}", t[num]));
                t[num] = v.to_string();
            }
        }
    }
    (t.concat(), what.join(", "))
}

/// A directory that looks like `original`'s (symbolic links to its entries), so that the
/// mutant's relative Includes, meshes and textures resolve.
fn mirror(original: &Path, dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    if let Ok(rd) = std::fs::read_dir(original.parent().unwrap()) {
        for e in rd.flatten() {
            let _ = std::os::unix::fs::symlink(e.path(), dir.join(e.file_name()));
        }
    }
}

/// Runs one mutant: its exit status, or what invariant broke.
fn check(dir: &Path, scene: &Path) -> Result<i32, String> {
    let image = dir.join("fuzz-out.pfm");
    let mut child = Command::new(exe())
        .arg(scene)
        .args([
            "--quiet",
            "--iterations",
            "1",
            "--photons",
            "2000",
            "--spp",
            "1",
            "--cropwindow",
            "0.45",
            "0.55",
            "0.45",
            "0.55",
            "--time-limit",
            "5",
            "--outfile",
        ])
        .arg(&image)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            return Err("still running after 60 s".into());
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    if err.contains("panicked") {
        return Err(format!("panic: {err}"));
    }
    match status.code() {
        Some(0) => {
            let img = caustica::imageio::read_image(&image)
                .map_err(|e| format!("exit 0 but no readable image: {}", e.message))?;
            if img.image.pixels.iter().flatten().any(|v| !v.is_finite()) {
                return Err("non-finite pixels".into());
            }
            Ok(0)
        }
        Some(1 | 2) if image.exists() => Err(format!("an image was written on error: {err}")),
        Some(1 | 2) if err.trim().is_empty() => Err("an error without a message".into()),
        Some(c @ (1 | 2)) => Ok(c),
        other => Err(format!("exit status {other:?}: {err}")),
    }
}

#[test]
fn mutated_scenes_exit_cleanly_with_a_finite_image_or_an_error() {
    let seeds = seeds();
    assert!(!seeds.is_empty());
    let root = std::env::temp_dir().join(format!("caustica-fuzz-{}", std::process::id()));
    let mut cases = Vec::new();
    let mut rng = Rng::new(0xf022);
    for k in 0..CASES {
        let (path, text) = &seeds[k % seeds.len()];
        let (mutant, what) = mutate(&mut rng, text);
        let dir = root.join(format!("case-{k}"));
        mirror(path, &dir);
        let scene = dir.join("fuzz-mutant.pbrt");
        std::fs::write(&scene, &mutant).unwrap();
        cases.push((k, path.clone(), what, dir, scene));
    }
    let rendered = std::sync::atomic::AtomicUsize::new(0);
    let failures: Vec<String> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..2)
            .map(|w| {
                let (cases, rendered) = (&cases, &rendered);
                s.spawn(move || {
                    let mut bad = Vec::new();
                    for (k, path, what, dir, scene) in cases.iter().skip(w).step_by(2) {
                        match check(dir, scene) {
                            Ok(0) => {
                                rendered.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            }
                            Ok(_) => {}
                            Err(e) => {
                                bad.push(format!("case {k} ({}: {what}): {e}", path.display()))
                            }
                        }
                    }
                    bad
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    let _ = std::fs::remove_dir_all(&root);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Mutations that leave a renderable scene must be common, or the test tests little.
    let rendered = rendered.into_inner();
    assert!(
        rendered >= CASES / 10,
        "only {rendered} of {CASES} mutants rendered"
    );
}
