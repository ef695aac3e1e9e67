//! The docs stay true: every command the README and docs/ tell a user to type names a
//! subcommand that exists, and every scenario, sweep, tuning, example, script, benchmark and page
//! they name is in the repository. A renamed command or a deleted file fails here instead of
//! on a newcomer's first day.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use clap::CommandFactory;
use scorbot_sim::cli::Cli;

/// The root of the repository.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// README.md and every page of docs/, with their text.
fn pages() -> Vec<(PathBuf, String)> {
    let mut paths = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    paths.extend(docs);
    paths
        .into_iter()
        .map(|path| {
            let text = std::fs::read_to_string(&path).unwrap();
            (path, text)
        })
        .collect()
}

/// The words that follow each occurrence of `prefix` in `text`, up to the next space or
/// punctuation a command cannot hold.
fn words_after<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    text.match_indices(prefix)
        .map(|(at, _)| {
            let rest = &text[at + prefix.len()..];
            let end = rest
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '_'))
                .unwrap_or(rest.len());
            &rest[..end]
        })
        .collect()
}

/// Every subcommand path of the command line: `run`, `sweep`, `sweep plan`, ….
fn subcommands() -> BTreeSet<String> {
    let command = Cli::command();
    let mut names = BTreeSet::new();
    for sub in command.get_subcommands() {
        names.insert(sub.get_name().to_owned());
        for nested in sub.get_subcommands() {
            names.insert(format!("{} {}", sub.get_name(), nested.get_name()));
        }
    }
    names
}

#[test]
fn every_documented_command_exists() {
    let known = subcommands();
    assert!(
        known.contains("run") && known.contains("sweep report"),
        "{known:?}"
    );
    let mut missing = Vec::new();
    for (path, text) in pages() {
        for prefix in ["scorbot-sim ", "cargo run --release -- "] {
            for (at, _) in text.match_indices(prefix) {
                let rest = &text[at + prefix.len()..];
                let words: Vec<&str> = rest
                    .split(|c: char| c.is_whitespace() || c == '`')
                    .filter(|w| !w.is_empty())
                    .take(2)
                    .collect();
                let is_word = |w: &str| w.chars().all(|c| c.is_ascii_lowercase() || c == '-');
                // Only what reads as a command: a lowercase word (not an option, a path or
                // the tail of an error message such as `scorbot-sim: s.toml: …`).
                let Some(first) = words.first().copied().filter(|w| is_word(w)) else {
                    continue;
                };
                let command = match words.get(1) {
                    Some(second) if first == "sweep" && is_word(second) => {
                        format!("sweep {second}")
                    }
                    _ => first.to_owned(),
                };
                if !known.contains(&command) {
                    missing.push(format!("{}: `{prefix}{command}`", path.display()));
                }
            }
        }
        for bench in words_after(&text, "cargo bench --bench ") {
            if !root().join("benches").join(format!("{bench}.rs")).is_file() {
                missing.push(format!("{}: benchmark {bench}", path.display()));
            }
        }
        for example in words_after(&text, "--example ") {
            if !root()
                .join("examples")
                .join(format!("{example}.rs"))
                .is_file()
            {
                missing.push(format!("{}: example {example}", path.display()));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "documented but absent:\n{}",
        missing.join("\n")
    );
}

#[test]
fn every_documented_file_exists() {
    let mut missing = Vec::new();
    for (path, text) in pages() {
        for folder in [
            "scenarios/",
            "sweeps/",
            "tunings/",
            "identifications/",
            "examples/",
            "scripts/",
            "benches/",
            "baselines/",
        ] {
            for (at, _) in text.match_indices(folder) {
                // Only a path of the repository: `scenarios/fig08_path.toml`, not
                // `runs/sweep/scenarios/3.toml` or a placeholder such as `scenarios/<name>.toml`.
                let before = text[..at].chars().next_back();
                if before
                    .is_some_and(|c| c.is_ascii_alphanumeric() || c == '/' || c == '_' || c == '.')
                {
                    continue;
                }
                let rest = &text[at..];
                let end = rest
                    .find(|c: char| !(c.is_ascii_alphanumeric() || "/_.-".contains(c)))
                    .unwrap_or(rest.len());
                let named = rest[..end].trim_end_matches('.');
                let is_file = named.len() > folder.len()
                    && Path::new(named).extension().is_some()
                    && !named.contains('*');
                if is_file && !root().join(named).exists() {
                    missing.push(format!("{}: {named}", path.display()));
                }
            }
        }
        // Relative Markdown links to pages and files.
        let base = path.parent().unwrap();
        for (at, _) in text.match_indices("](") {
            let rest = &text[at + 2..];
            let Some(end) = rest.find(')') else { continue };
            let target = &rest[..end];
            if target.starts_with("http") || target.starts_with('#') || target.contains(' ') {
                continue;
            }
            let file = target.split('#').next().unwrap();
            if !file.is_empty() && !base.join(file).exists() {
                missing.push(format!("{}: link {target}", path.display()));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "documented but absent:\n{}",
        missing.join("\n")
    );
}
