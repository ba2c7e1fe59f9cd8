//! Docs that check themselves.
//!
//! - `docs/quality.md` is exactly [`mipfit_cli::quality::to_markdown`] of the committed table
//!   (`tests/quality_table.json`): the function the generator (`examples/quality_table.rs`)
//!   writes it with.
//! - Every path that `docs/equations.md`, `README.md` and `ARCHITECTURE.md` name exists:
//!   relative Markdown links (`[text](path)`, resolved from the document's folder), and
//!   backticked spans outside fenced code blocks that are meant as paths:
//!   - **repository paths**: spans whose first component is an entry of the repository root
//!     (`crates/…`, `docs/…`, `.ci/run`, `ARCHITECTURE.md`), with an optional `:LINE` (the file
//!     has that many lines) or `::item` (the item is declared in the file), brace lists
//!     (`{a,b}.wgsl`) expanded and `*` in the last component matched;
//!   - **shared paths**: `../shared/…`, resolved beside the repository (checked when that folder
//!     is there, as it is in CI);
//!   - **short file names**: spans without spaces ending in `/` or in `.rs`, `.wgsl`, `.md`,
//!     `.toml`, `.sh` or `.py` (`fit/bfgs.rs`, `tests/render.rs`, `src/shaders/`) must be the
//!     tail of a path in the repository;
//!   - **Rust paths**: `mipfit_crate::module::Item::member` resolves module by module to a file
//!     of that crate, then each item is declared (or re-exported) there and each member
//!     (method, variant, field) declared in the crate. A path without a crate prefix
//!     (`level::select_level`, `TexelProblem::direct_errors`) must resolve in some crate whose
//!     top-level module or declared type it starts with; one that starts with neither is
//!     another crate's (`dfd::Basic::from_format_with`) and is not checked.
//!
//!   Not checked: output names (`mipfit-demo/report/report.html`, `./mipfit-demo/`), flags,
//!   metadata keys and formulas.

use mipfit_cli::quality::{from_json, to_markdown};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("repository root")
}

fn read(rel: &str) -> String {
    let p = root().join(rel);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn quality_md_is_the_rendering_of_the_committed_table() {
    let json: serde_json::Value =
        serde_json::from_str(include_str!("quality_table.json")).expect("quality_table.json");
    let rows = from_json(&json).expect("quality_table.json has the expected shape");
    let want = to_markdown(&rows);
    let got = read("docs/quality.md");
    if got != want {
        let first = got
            .lines()
            .zip(want.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(got.lines().count().min(want.lines().count()));
        panic!(
            "docs/quality.md is not the rendering of tests/quality_table.json (regenerate: \
             cargo run --release -p mipfit-cli --example quality_table); first difference at \
             line {}:\n  file:     {:?}\n  rendered: {:?}",
            first + 1,
            got.lines().nth(first).unwrap_or("<end>"),
            want.lines().nth(first).unwrap_or("<end>")
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Reading Markdown
// ---------------------------------------------------------------------------------------------

/// Backticked spans outside fenced code blocks, with their line numbers (a span never crosses
/// a blank line, so a stray backtick cannot pair with one in a later paragraph).
fn code_spans(md: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut para: Vec<(usize, &str)> = Vec::new();
    let mut fenced = false;
    let mut flush = |para: &mut Vec<(usize, &str)>| {
        let text: String = para.iter().map(|(_, l)| format!("{l}\n")).collect();
        let mut offsets = Vec::new();
        let mut at = 0;
        for (n, l) in para.iter() {
            offsets.push((at, *n));
            at += l.len() + 1;
        }
        let line_of = |pos: usize| {
            offsets
                .iter()
                .rev()
                .find(|(o, _)| *o <= pos)
                .map_or(0, |(_, n)| *n)
        };
        let mut pos = 0;
        let parts: Vec<&str> = text.split('`').collect();
        for (i, part) in parts.iter().enumerate() {
            if i % 2 == 1 && i + 1 < parts.len() {
                out.push((line_of(pos), part.replace('\n', " ")));
            }
            pos += part.len() + 1;
        }
        para.clear();
    };
    for (i, line) in md.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            flush(&mut para);
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        if line.trim().is_empty() {
            flush(&mut para);
        } else {
            para.push((i + 1, line));
        }
    }
    flush(&mut para);
    out
}

/// Targets of Markdown links and images (`[text](target)`) outside fenced code blocks.
fn links(md: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut fenced = false;
    for (i, line) in md.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        let mut rest = line;
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else { break };
            out.push((i + 1, after[..end].trim().to_string()));
            rest = &after[end..];
        }
    }
    out
}

/// `a{b,c}d` → `abd`, `acd` (nested lists and several lists too); spaces after commas inside
/// a list are dropped.
fn expand_braces(s: &str) -> Vec<String> {
    let Some(open) = s.find('{') else {
        return vec![s.to_string()];
    };
    let Some(close) = s[open..].find('}').map(|c| open + c) else {
        return vec![s.to_string()];
    };
    let (head, body, tail) = (&s[..open], &s[open + 1..close], &s[close + 1..]);
    body.split(',')
        .flat_map(|alt| expand_braces(&format!("{head}{}{tail}", alt.trim())))
        .collect()
}

// ---------------------------------------------------------------------------------------------
// The repository
// ---------------------------------------------------------------------------------------------

/// Every file and folder of the repository (relative, `/`-separated), without `.git` and build
/// output.
fn repository_paths() -> &'static BTreeSet<String> {
    static PATHS: std::sync::OnceLock<BTreeSet<String>> = std::sync::OnceLock::new();
    PATHS.get_or_init(|| {
        fn walk(root: &Path, dir: &Path, out: &mut BTreeSet<String>) {
            for e in std::fs::read_dir(dir).unwrap().flatten() {
                let p = e.path();
                let name = e.file_name().to_string_lossy().into_owned();
                if name == ".git" || name == "target" {
                    continue;
                }
                let rel = p
                    .strip_prefix(root)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                if p.is_dir() {
                    out.insert(format!("{rel}/"));
                    walk(root, &p, out);
                } else {
                    out.insert(rel);
                }
            }
        }
        let mut out = BTreeSet::new();
        let r = root();
        walk(&r, &r, &mut out);
        out
    })
}

fn top_level_entries() -> BTreeSet<String> {
    std::fs::read_dir(root())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != ".git" && n != "target")
        .collect()
}

/// `*` within one path component.
fn glob_match(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == name;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !name.starts_with(first) || !name.ends_with(last) || name.len() < first.len() + last.len() {
        return false;
    }
    let mut rest = &name[first.len()..name.len() - last.len()];
    for mid in &parts[1..parts.len() - 1] {
        match rest.find(mid) {
            Some(i) => rest = &rest[i + mid.len()..],
            None => return false,
        }
    }
    true
}

/// The path exists under `base` (`*` allowed in the last component).
fn exists_under(base: &Path, rel: &str) -> bool {
    let rel = rel.trim_end_matches('/');
    if !rel.contains('*') {
        return base.join(rel).exists();
    }
    let (dir, pat) = rel.rsplit_once('/').unwrap_or(("", rel));
    std::fs::read_dir(base.join(dir))
        .map(|rd| {
            rd.flatten()
                .any(|e| glob_match(pat, &e.file_name().to_string_lossy()))
        })
        .unwrap_or(false)
}

fn is_ident(s: &str) -> bool {
    !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.starts_with(|c: char| c.is_ascii_digit())
}

fn ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// `text` has `word` as a whole identifier at `at`.
fn whole_word_at(text: &str, at: usize, word: &str) -> bool {
    let before = text[..at].chars().next_back();
    let after = text[at + word.len()..].chars().next();
    !before.is_some_and(ident_char) && !after.is_some_and(ident_char)
}

/// `text` declares `name` with one of `keywords` (each followed by a space).
fn declares_with(text: &str, name: &str, keywords: &[&str]) -> bool {
    keywords.iter().any(|k| {
        let needle = format!("{k} {name}");
        text.match_indices(&needle).any(|(i, _)| {
            whole_word_at(text, i + k.len() + 1, name)
                && !text[..i].chars().next_back().is_some_and(ident_char)
        })
    })
}

/// `text` declares `name` (`fn`, `struct`, `enum`, `const`, `static`, `type`, `trait`, `mod`,
/// `union`, `macro_rules!`).
fn declares(text: &str, name: &str) -> bool {
    const KEYWORDS: &[&str] = &[
        "fn",
        "struct",
        "enum",
        "const",
        "static",
        "type",
        "trait",
        "mod",
        "union",
        "macro_rules!",
    ];
    declares_with(text, name, KEYWORDS)
}

/// `text` has `name` as an enum variant or struct field: a line that starts with it (after
/// `pub`), followed by `,`, `(`, `{`, `:`, `=` or nothing.
fn declares_member(text: &str, name: &str) -> bool {
    text.lines().any(|l| {
        let t = l.trim_start();
        let t = t
            .strip_prefix("pub(crate) ")
            .or_else(|| t.strip_prefix("pub "))
            .unwrap_or(t);
        t.strip_prefix(name).is_some_and(|rest| {
            let rest = rest.trim_start();
            rest.is_empty() || rest.starts_with([',', '(', '{', ':', '='])
        })
    })
}

/// `text` re-exports `name` in a `pub use` statement.
fn reexports(text: &str, name: &str) -> bool {
    text.match_indices("pub use ").any(|(i, _)| {
        let stmt = &text[i..];
        let stmt = &stmt[..stmt.find(';').unwrap_or(stmt.len())];
        stmt.match_indices(name)
            .any(|(j, _)| whole_word_at(stmt, j, name))
    })
}

/// A workspace crate: its Rust name and `src/` folder.
fn crates() -> Vec<(String, PathBuf)> {
    let dir = root().join("crates");
    let mut v: Vec<(String, PathBuf)> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().join("src/lib.rs").is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().replace('-', "_"),
                e.path().join("src"),
            )
        })
        .collect();
    v.sort();
    v
}

fn rust_files(src: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The file of child module `name` of the module in `file` (`a.rs` → `a/name.rs`).
fn child_module(src: &Path, file: &Path, name: &str) -> Option<PathBuf> {
    let stem = file.file_stem()?.to_string_lossy();
    let dir = if file.parent() == Some(src) && stem == "lib" || stem == "mod" {
        file.parent()?.to_path_buf()
    } else {
        file.with_extension("")
    };
    [
        dir.join(format!("{name}.rs")),
        dir.join(name).join("mod.rs"),
    ]
    .into_iter()
    .find(|p| p.is_file())
}

/// Resolves `parts` (modules, then items and members) in the crate at `src`, from its root.
fn resolve_in_crate(src: &Path, parts: &[&str]) -> Result<(), String> {
    let mut file = src.join("lib.rs");
    let mut i = 0;
    while i < parts.len() {
        match child_module(src, &file, parts[i]) {
            Some(f) => file = f,
            None => break,
        }
        i += 1;
    }
    if i == parts.len() {
        return Ok(());
    }
    let text = std::fs::read_to_string(&file).unwrap();
    let files: Vec<String> = rust_files(src)
        .iter()
        .map(|f| std::fs::read_to_string(f).unwrap())
        .collect();
    let item = parts[i];
    let declared_here = declares(&text, item);
    let reexported = reexports(&text, item) && files.iter().any(|t| declares(t, item));
    if !declared_here && !reexported {
        return Err(format!(
            "`{item}` is not declared or re-exported in {}",
            file.strip_prefix(root()).unwrap_or(&file).display()
        ));
    }
    for member in &parts[i + 1..] {
        if !files
            .iter()
            .any(|t| declares(t, member) || declares_member(t, member))
        {
            return Err(format!(
                "`{member}` (member of `{item}`) is declared nowhere in {}",
                src.strip_prefix(root()).unwrap_or(src).display()
            ));
        }
    }
    Ok(())
}

/// A bare item name as `docs/equations.md` writes them beside a path (`fill_gutter`,
/// `TargetLevel`): an identifier of three or more characters with an underscore or a capital
/// first letter (so not `m`, `D` or a mode name such as `reference`).
fn is_item_name(span: &str) -> bool {
    is_ident(span)
        && span.len() >= 3
        && (span.contains('_') || span.starts_with(|c: char| c.is_ascii_uppercase()))
}

/// `name` is declared (as an item or a member) somewhere in crate `krate`.
fn check_item_in_crate(krate: &str, name: &str) -> Result<(), String> {
    let all = crates();
    let Some((_, src)) = all.iter().find(|(n, _)| n == krate) else {
        return Err(format!("no crate {krate}"));
    };
    let found = rust_files(src).iter().any(|f| {
        let t = std::fs::read_to_string(f).unwrap();
        declares(&t, name) || declares_member(&t, name)
    });
    if found {
        Ok(())
    } else {
        Err(format!("declared nowhere in {krate}"))
    }
}

/// What a span is, for checking.
#[derive(Debug, PartialEq)]
enum Named {
    /// Relative to the repository root, with an optional line or item.
    Repo {
        path: String,
        line: Option<usize>,
        item: Option<String>,
    },
    /// `../shared/…`.
    Shared(String),
    /// The tail of some repository path.
    Tail(String),
    /// `a::b::c`.
    Rust(Vec<String>),
}

const SOURCE_EXTENSIONS: &[&str] = &[".rs", ".wgsl", ".md", ".toml", ".sh", ".py"];

/// What `span` (one brace alternative) names, if it is meant as a path.
fn classify(span: &str, top: &BTreeSet<String>) -> Option<Named> {
    let s = span.trim();
    if s.is_empty() || s.contains(char::is_whitespace) || s.starts_with("./") {
        return None;
    }
    if let Some(rest) = s.strip_prefix("../shared/") {
        return Some(Named::Shared(rest.to_string()));
    }
    if !s.contains('/') && s.contains("::") {
        let parts: Vec<String> = s.split("::").map(str::to_string).collect();
        return parts
            .iter()
            .all(|p| is_ident(p))
            .then_some(Named::Rust(parts));
    }
    // `path:LINE` and `path::item`.
    let (path, item) = match s.split_once("::") {
        Some((p, i)) if is_ident(i) => (p, Some(i.to_string())),
        Some(_) => return None,
        None => (s, None),
    };
    let (path, line) = match path.rsplit_once(':') {
        Some((p, n)) if n.chars().all(|c| c.is_ascii_digit()) && !n.is_empty() => {
            (p, Some(n.parse().unwrap()))
        }
        _ => (path, None),
    };
    let first = path.split('/').next().unwrap_or("");
    if top.contains(first) && (path.contains('/') || path.contains('.')) {
        return Some(Named::Repo {
            path: path.to_string(),
            line,
            item,
        });
    }
    let named_file = SOURCE_EXTENSIONS.iter().any(|e| path.ends_with(e));
    let folder = path.ends_with('/') && !path.trim_matches('/').is_empty();
    if (named_file || folder) && !path.starts_with('/') && line.is_none() && item.is_none() {
        return Some(Named::Tail(path.to_string()));
    }
    None
}

/// `Ok(true)`: exists; `Ok(false)`: not ours to check; `Err`: missing.
fn check(named: &Named) -> Result<bool, String> {
    let root = root();
    match named {
        Named::Repo { path, line, item } => {
            if !exists_under(&root, path) {
                return Err(format!("{path} does not exist"));
            }
            let file = root.join(path);
            if let Some(n) = line {
                let lines = std::fs::read_to_string(&file).map_or(0, |t| t.lines().count());
                if *n == 0 || *n > lines {
                    return Err(format!("{path} has {lines} lines, not {n}"));
                }
            }
            if let Some(item) = item {
                let text = std::fs::read_to_string(&file).unwrap_or_default();
                if !declares(&text, item) {
                    return Err(format!("{path} declares no `{item}`"));
                }
            }
            Ok(true)
        }
        Named::Shared(rest) => {
            let shared = root.join("../shared");
            if !shared.is_dir() {
                println!("SKIP: ../shared/{rest}: no ../shared beside the repository");
                return Ok(false);
            }
            if exists_under(&shared, rest) {
                Ok(true)
            } else {
                Err(format!("../shared/{rest} does not exist"))
            }
        }
        Named::Tail(tail) => {
            let t = tail.trim_start_matches('/');
            let found = repository_paths().iter().any(|p| {
                p.trim_end_matches('/') == t.trim_end_matches('/')
                    || p.ends_with(&format!("/{t}"))
                    || (t.ends_with('/') && p.ends_with(&format!("/{t}")))
            });
            if found {
                Ok(true)
            } else {
                Err(format!(
                    "no file or folder of the repository ends in {tail}"
                ))
            }
        }
        Named::Rust(parts) => {
            let parts: Vec<&str> = parts.iter().map(String::as_str).collect();
            let all = crates();
            if parts[0].starts_with("mipfit_") {
                let Some((_, src)) = all.iter().find(|(n, _)| n == parts[0]) else {
                    return Err(format!("no crate {}", parts[0]));
                };
                return resolve_in_crate(src, &parts[1..]).map(|()| true);
            }
            // No crate prefix: resolved in the crates with such a top-level module, else its
            // members looked up in the crates that declare such a type.
            let texts = |src: &Path| -> Vec<String> {
                rust_files(src)
                    .iter()
                    .map(|f| std::fs::read_to_string(f).unwrap())
                    .collect()
            };
            let mut errors = Vec::new();
            let with_module: Vec<&PathBuf> = all
                .iter()
                .filter(|(_, src)| child_module(src, &src.join("lib.rs"), parts[0]).is_some())
                .map(|(_, s)| s)
                .collect();
            for src in &with_module {
                match resolve_in_crate(src, &parts) {
                    Ok(()) => return Ok(true),
                    Err(e) => errors.push(e),
                }
            }
            if with_module.is_empty() {
                const TYPES: &[&str] = &["struct", "enum", "trait", "type"];
                for (_, src) in &all {
                    let t = texts(src);
                    if !t.iter().any(|t| declares_with(t, parts[0], TYPES)) {
                        continue;
                    }
                    match parts[1..]
                        .iter()
                        .find(|m| !t.iter().any(|t| declares(t, m) || declares_member(t, m)))
                    {
                        None => return Ok(true),
                        Some(m) => errors.push(format!(
                            "`{m}` (member of `{}`) is declared nowhere in {}",
                            parts[0],
                            src.strip_prefix(&root).unwrap_or(src).display()
                        )),
                    }
                }
            }
            if errors.is_empty() {
                // Neither a module nor a type of ours: another crate's path.
                return Ok(false);
            }
            Err(errors.join("; "))
        }
    }
}

/// Checks every link and named path of the document `rel`; returns the failures and how many
/// of each kind were checked.
fn check_document(rel: &str, bare_items: bool) -> (Vec<String>, [usize; 5]) {
    let text = read(rel);
    let top = top_level_entries();
    let doc_dir = root().join(rel).parent().unwrap().to_path_buf();
    let mut failures = Vec::new();
    // Links, repository paths, shared paths, tails, Rust paths.
    let mut counts = [0usize; 5];
    for (line, target) in links(&text) {
        if target.contains("://") || target.starts_with('#') || target.starts_with("mailto:") {
            continue;
        }
        let path = target.split('#').next().unwrap_or("");
        counts[0] += 1;
        if !doc_dir.join(path).exists() {
            failures.push(format!("{rel}:{line}: link target {target} does not exist"));
        }
    }
    // The crate of the last `mipfit_*` path on the current line, for bare item names.
    let mut context: Option<(usize, String)> = None;
    for (line, span) in code_spans(&text) {
        if bare_items && is_item_name(&span) {
            if let Some((_, krate)) = context.as_ref().filter(|(l, _)| *l == line) {
                counts[4] += 1;
                if let Err(e) = check_item_in_crate(krate, &span) {
                    failures.push(format!("{rel}:{line}: `{span}` (in {krate}): {e}"));
                }
            }
            continue;
        }
        for alt in expand_braces(&span) {
            let Some(named) = classify(&alt, &top) else {
                continue;
            };
            if let Named::Rust(parts) = &named {
                if parts[0].starts_with("mipfit_") {
                    context = Some((line, parts[0].clone()));
                }
            }
            let kind = match named {
                Named::Repo { .. } => 1,
                Named::Shared(_) => 2,
                Named::Tail(_) => 3,
                Named::Rust(_) => 4,
            };
            match check(&named) {
                Ok(true) => counts[kind] += 1,
                Ok(false) => {}
                Err(e) => failures.push(format!("{rel}:{line}: `{span}`: {e}")),
            }
        }
    }
    (failures, counts)
}

/// Fails with every missing path; `min` is the least number of paths of each kind the document
/// is known to name (so that a broken extraction cannot pass by checking nothing).
fn assert_document(rel: &str, bare_items: bool, min: [usize; 5]) {
    let (failures, counts) = check_document(rel, bare_items);
    assert!(
        failures.is_empty(),
        "{} stale paths:\n{}",
        failures.len(),
        failures.join("\n")
    );
    for (k, (got, want)) in [
        "links",
        "repository paths",
        "shared paths",
        "file names",
        "Rust paths",
    ]
    .iter()
    .zip(counts.iter().zip(min))
    {
        assert!(
            *got >= want,
            "{rel}: only {got} {k} checked, at least {want} expected: the extraction is broken"
        );
    }
}

#[test]
fn every_path_in_equations_md_exists() {
    assert_document("docs/equations.md", true, [0, 5, 2, 0, 30]);
}

#[test]
fn every_link_and_path_in_readme_and_architecture_exists() {
    assert_document("README.md", false, [1, 10, 1, 2, 1]);
    assert_document("ARCHITECTURE.md", false, [0, 1, 0, 10, 5]);
}

/// The checks themselves: what is and is not taken for a path, and that a stale one fails.
#[test]
fn path_checks_tell_paths_from_other_spans_and_fail_on_stale_ones() {
    let top = top_level_entries();
    let c = |s: &str| classify(s, &top);
    assert!(matches!(
        c("crates/mipfit-core/src/lib.rs"),
        Some(Named::Repo { .. })
    ));
    assert!(matches!(c("fit/bfgs.rs"), Some(Named::Tail(_))));
    assert!(matches!(
        c("mipfit_core::fit::bfgs::minimize"),
        Some(Named::Rust(_))
    ));
    assert!(matches!(c("../shared/data"), Some(Named::Shared(_))));
    for not_a_path in [
        "mipfit-demo/report/report.html",
        "./mipfit-demo/",
        "--mesh plane|sphere|torus|bunny|FILE.obj|.gltf|.glb|.ply",
        "mipfit.method",
        "K²/2",
        "1/sqrt(p₀+1)",
        "/",
        "p = 2/α² − 2",
    ] {
        assert_eq!(c(not_a_path), None, "{not_a_path}");
    }
    assert_eq!(
        expand_braces("crates/mipfit-gpu/src/shaders/{reference,accumulate}.wgsl"),
        vec![
            "crates/mipfit-gpu/src/shaders/reference.wgsl",
            "crates/mipfit-gpu/src/shaders/accumulate.wgsl"
        ]
    );
    assert_eq!(
        expand_braces("mipfit_render::texture::{lod, sample_filtered}"),
        vec![
            "mipfit_render::texture::lod",
            "mipfit_render::texture::sample_filtered"
        ]
    );
    let ok = |s: &str| check(&c(s).unwrap());
    for good in [
        "crates/mipfit-core/src/error/half_vector.rs",
        "crates/mipfit-core/src/error/half_vector.rs::pair_patch",
        "crates/mipfit-core/src/lib.rs:1",
        "benches/results/render-vm-*.md",
        "tests/render.rs",
        "mipfit_core::fit::bfgs::minimize",
        "mipfit_core::error::half_vector::TexelProblem::direct_errors",
        "mipfit_io::write_chain",
        "mipfit_render::level::LevelRule::Feedback",
        "level::select_level",
        "TexelProblem::direct_errors",
    ] {
        assert_eq!(ok(good), Ok(true), "{good}");
    }
    assert_eq!(ok("dfd::Basic::from_format_with"), Ok(false));
    for stale in [
        "crates/mipfit-render/src/metrics.rs",
        "crates/mipfit-render/src/mesh/obj.rs",
        "crates/mipfit-core/src/error/half_vector.rs::no_such_item",
        "crates/mipfit-core/src/lib.rs:100000",
        "benches/results/no-such-*.md",
        "fit/no_such_file.rs",
        "mipfit_render::metrics::shimmer",
        "mipfit_render::mesh::builtin_mesh",
        "mipfit_core::fit::bfgs::no_such_fn",
        "mipfit_render::level::LevelRule::NoSuchVariant",
        "mipfit_nothing::x",
        "level::no_such_fn",
    ] {
        assert!(ok(stale).is_err(), "{stale} passed: {:?}", ok(stale));
    }
}

/// The README's exit-code table is exactly `mipfit_cli::exit::CODES`: the codes, in order, and
/// their meanings word for word (exit.rs is the one definition).
#[test]
fn readme_exit_codes_are_exit_rs() {
    let readme = read("README.md");
    let start = readme
        .find("### Exit codes")
        .expect("README has an exit-code section");
    let rows: Vec<(i32, String)> = readme[start..]
        .lines()
        .skip_while(|l| !l.starts_with("| code"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").map(str::trim).collect();
            assert_eq!(cells.len(), 2, "README exit-code row {l:?}");
            let code = cells[0].parse().unwrap_or_else(|_| panic!("code in {l:?}"));
            (code, cells[1].to_string())
        })
        .collect();
    let expected: Vec<(i32, String)> = mipfit_cli::exit::CODES
        .iter()
        .map(|(c, m)| (*c, m.to_string()))
        .collect();
    assert_eq!(
        rows, expected,
        "README.md's exit-code table differs from crates/mipfit-cli/src/exit.rs (CODES)"
    );
}
