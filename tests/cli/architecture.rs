// Architecture checks of the rollsweep workspace (ARCHITECTURE.md), std only:
//   1. crate layering: every internal dependency goes to a strictly lower layer (LAYERS);
//   2. no module cycle in any crate, neither among its top-level modules nor among the children
//      of any module folder (`crate::b::X` written in a is an edge a -> b; `super::` resolves too).
// No inner attributes or `//!` docs: it works as a test file of its own and as `mod architecture;`.
// `cargo test --test <binary> architecture -- --nocapture` prints every crate's module graph.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::fs;
use std::path::{Path, PathBuf};

/// Every crate under crates/, its layer and why. Dependencies point strictly down, so the crates
/// of one layer never know each other.
const LAYERS: &[(&str, u32, &str)] = &[
    (
        "rollsweep-model",
        0,
        "pure numerics; takes the road as a function of time",
    ),
    (
        "rollsweep-road",
        0,
        "road excitation; independent of the vehicle model",
    ),
    (
        "rollsweep-study",
        1,
        "the study engine over model + road: study files, plans, runs",
    ),
    (
        "rollsweep-analysis",
        2,
        "works on what studies wrote; a sibling of cluster",
    ),
    (
        "rollsweep-cluster",
        2,
        "runs studies on a cluster; a sibling of analysis",
    ),
    (
        "rollsweep",
        3,
        "the binary (crates/cli): a front end, nothing depends on it",
    ),
    (
        "rollsweep-py",
        3,
        "the Python binding: a front end like the binary",
    ),
];

/// Whether code in `#[cfg(test)]` modules counts. It does not: a unit test may drive its module
/// through the crate's front door (model's adams tests use `crate::Case`) without coupling modules.
const COUNT_TEST_CODE: bool = false;

fn layer(name: &str) -> Option<u32> {
    LAYERS.iter().find(|l| l.0 == name).map(|l| l.1)
}

/// The nearest directory at or above this test's crate whose Cargo.toml has `[workspace]`.
fn workspace_root() -> PathBuf {
    let start = Path::new(env!("CARGO_MANIFEST_DIR"));
    let is_root = |d: &&Path| {
        let toml = fs::read_to_string(d.join("Cargo.toml")).unwrap_or_default();
        toml.lines().any(|l| l.trim() == "[workspace]")
    };
    let root = start.ancestors().find(is_root);
    root.unwrap_or_else(|| {
        panic!(
            "no Cargo.toml with [workspace] at or above {}",
            start.display()
        )
    })
    .into()
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// The Cargo.toml of every crates/*/, sorted, with its path relative to the root.
fn manifests(root: &Path) -> Vec<(PathBuf, Manifest)> {
    let list =
        fs::read_dir(root.join("crates")).unwrap_or_else(|e| panic!("cannot list crates/: {e}"));
    let mut dirs: Vec<PathBuf> = list.filter_map(|e| Some(e.ok()?.path())).collect();
    dirs.retain(|d| d.join("Cargo.toml").is_file());
    dirs.sort();
    let shown = |d: &Path| {
        d.join("Cargo.toml")
            .strip_prefix(root)
            .map(|p| p.display().to_string())
    };
    dirs.into_iter()
        .map(|d| {
            let m = parse_manifest(&shown(&d).unwrap_or_default(), &read(&d.join("Cargo.toml")));
            (d, m)
        })
        .collect()
}

// ------------------------------------------------------------------------ 1. crate layering

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Normal,
    Dev,
} // build-dependencies count as Normal: they are linked code too

#[derive(Debug)]
struct Dep {
    name: String,
    kind: Kind,
    line: usize,
}

#[derive(Debug)]
struct Manifest {
    path: String,
    name: String,
    deps: Vec<Dep>,
}

fn unquote(s: &str) -> String {
    s.trim().trim_matches(['"', '\'']).to_string()
}

/// The dependency table a section header names, if any: `dependencies`, `dev-dependencies`,
/// `build-dependencies`, their `target.<cfg>.` forms, and `dependencies.<name>` (Some(name)).
fn dep_table(section: &str) -> Option<(Kind, Option<String>)> {
    let mut s = section;
    if let Some(rest) = s.strip_prefix("target.") {
        let tables = ["dependencies", "dev-dependencies", "build-dependencies"];
        s = &rest[tables
            .iter()
            .filter_map(|t| rest.find(&format!(".{t}")))
            .min()?
            + 1..];
    }
    let (table, dep) = s
        .split_once('.')
        .map_or((s, None), |(t, d)| (t, Some(unquote(d))));
    match table {
        "dependencies" | "build-dependencies" => Some((Kind::Normal, dep)),
        "dev-dependencies" => Some((Kind::Dev, dep)),
        _ => None,
    }
}

/// A minimal Cargo.toml reader: the package name and every dependency, with kind and line
/// (`name.workspace = true`, `name = "1"`, `name = { …, package = "real" }`, `[dependencies.name]`).
fn parse_manifest(path: &str, text: &str) -> Manifest {
    let mut m = Manifest {
        path: path.to_string(),
        name: String::new(),
        deps: Vec::new(),
    };
    let mut section = String::new();
    for (n, line) in text.lines().enumerate().map(|(n, l)| (n + 1, l.trim())) {
        if let Some(header) = line.strip_prefix('[') {
            section = header.trim_end_matches(']').trim().to_string();
            if let Some((kind, Some(name))) = dep_table(&section) {
                m.deps.push(Dep {
                    name,
                    kind,
                    line: n,
                });
            }
            continue;
        }
        let Some((key, value)) = line.split_once('=').filter(|_| !line.starts_with('#')) else {
            continue;
        };
        let key = unquote(key);
        match dep_table(&section) {
            None if section == "package" && key == "name" => m.name = unquote(value),
            Some((_, Some(_))) if key == "package" => {
                m.deps
                    .last_mut()
                    .expect("pushed at its [dependencies.x] header")
                    .name = unquote(value)
            }
            Some((kind, None)) => {
                let package = |kv: &str| {
                    kv.split_once('=')
                        .filter(|(k, _)| k.trim() == "package")
                        .map(|kv| unquote(kv.1))
                };
                let renamed = value.split([',', '{', '}']).find_map(package);
                let name =
                    renamed.unwrap_or_else(|| unquote(key.split('.').next().unwrap_or_default()));
                m.deps.push(Dep {
                    name,
                    kind,
                    line: n,
                });
            }
            _ => {}
        }
    }
    m
}

/// Every breach of LAYERS: crates missing from it, normal dependencies that do not go strictly
/// down, dev-dependencies that reach up into a front end (the top layer).
fn layering_violations(manifests: &[Manifest]) -> Vec<String> {
    let top = LAYERS
        .iter()
        .map(|l| l.1)
        .max()
        .expect("LAYERS is not empty");
    let mut out = Vec::new();
    for m in manifests {
        let Some(from) = layer(&m.name) else {
            out.push(format!(
                "{}: crate `{}` is not in the layer table: add it to LAYERS in \
                tests/architecture.rs with a reason",
                m.path, m.name
            ));
            continue;
        };
        for d in m
            .deps
            .iter()
            .filter(|d| d.name.starts_with("rollsweep") && d.name != m.name)
        {
            let (at, name) = (format!("{}:{}", m.path, d.line), &d.name);
            let Some(to) = layer(name) else {
                out.push(format!(
                    "{at}: `{name}` is not in the layer table: add it to LAYERS with a reason"
                ));
                continue;
            };
            let (bad, dev, rule) = match d.kind {
                Kind::Normal => (
                    to >= from,
                    "",
                    "a crate depends only on strictly lower layers",
                ),
                Kind::Dev => (
                    to == top && from < top,
                    " (dev)",
                    "dev-dependencies must not reach up into a front end",
                ),
            };
            if bad {
                out.push(format!(
                    "{at}: {} (layer {from}) -> {name}{dev} (layer {to}): {rule}",
                    m.name
                ));
            }
        }
    }
    out
}

// ------------------------------------------------------------------------ 2. module cycles

/// The source with comments and string/char literals blanked out, newlines kept (so line
/// numbers stay right): what is left is code.
fn strip(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let at = |k: usize, ch: char| c.get(k) == Some(&ch);
    let (mut out, mut i) = (String::with_capacity(src.len()), 0);
    while i < c.len() {
        let end = if at(i, '/') && at(i + 1, '/') {
            c[i..]
                .iter()
                .position(|&ch| ch == '\n')
                .map_or(c.len(), |p| i + p)
        } else if at(i, '/') && at(i + 1, '*') {
            let (mut depth, mut j) = (1, i + 2); // block comments nest
            while j < c.len() && depth > 0 {
                if at(j, '/') && at(j + 1, '*') {
                    (depth, j) = (depth + 1, j + 2)
                } else if at(j, '*') && at(j + 1, '/') {
                    (depth, j) = (depth - 1, j + 2)
                } else {
                    j += 1
                }
            }
            j.min(c.len())
        } else if let Some(end) = raw_string_end(&c, i) {
            end
        } else if at(i, '"') {
            let mut j = i + 1;
            while j < c.len() && c[j] != '"' {
                j += if c[j] == '\\' { 2 } else { 1 }
            }
            (j + 1).min(c.len())
        } else if at(i, '\'') && (at(i + 1, '\\') || at(i + 2, '\'')) {
            let from = if at(i + 1, '\\') { i + 3 } else { i + 2 }; // a char literal, not a lifetime
            c.get(from..)
                .and_then(|r| r.iter().position(|&ch| ch == '\''))
                .map_or(c.len(), |p| from + p + 1)
        } else {
            out.push(c[i]);
            i += 1;
            continue;
        };
        out.extend(
            c[i..end]
                .iter()
                .map(|&ch| if ch == '\n' { '\n' } else { ' ' }),
        );
        i = end;
    }
    out
}

/// The end of the raw string (`r"…"`, `r#"…"#`, `br"…"`) starting at `i`, if one does.
fn raw_string_end(c: &[char], i: usize) -> Option<usize> {
    let after_word = i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_');
    let start = match c[i] {
        'r' if !after_word => i + 1,
        'b' if !after_word && c.get(i + 1) == Some(&'r') => i + 2,
        _ => return None,
    };
    let hashes = c[start..].iter().take_while(|&&ch| ch == '#').count();
    if c.get(start + hashes) != Some(&'"') {
        return None;
    } // an identifier, or `r#ident`
    let close: Vec<char> = std::iter::once('"')
        .chain(std::iter::repeat_n('#', hashes))
        .collect();
    let found = (start + hashes + 1..c.len()).find(|&j| c[j..].starts_with(&close));
    Some(found.map_or(c.len(), |j| j + close.len()))
}

/// Words, `::` and single punctuation characters of stripped code, with their line numbers.
fn tokens(code: &str) -> Vec<(String, usize)> {
    let c: Vec<char> = code.chars().collect();
    let word = |ch: char| ch.is_alphanumeric() || ch == '_';
    let (mut out, mut i, mut line) = (Vec::new(), 0, 1);
    while i < c.len() {
        let start = i;
        if word(c[i]) {
            while i < c.len() && word(c[i]) {
                i += 1
            }
        } else {
            i += if c[i] == ':' && c.get(i + 1) == Some(&':') {
                2
            } else {
                1
            };
        }
        if !c[start].is_whitespace() {
            out.push((c[start..i].iter().collect(), line))
        }
        if c[start] == '\n' {
            line += 1
        }
    }
    out
}

fn is_ident(s: &str) -> bool {
    s.starts_with(|ch: char| ch.is_alphabetic() || ch == '_')
}

/// The paths of the path or use tree at `t[*i]`, moving `i` past it: `a::{b, c::{d, e as f}, *}`
/// gives a::b, a::c::d, a::c::e and a. Stops at anything else (`::<`, `(`, `;`).
fn use_tree(t: &[(String, usize)], i: &mut usize) -> Vec<Vec<String>> {
    let tok = |k: usize| t.get(k).map_or("", |x| x.0.as_str());
    let mut prefix = Vec::new();
    while is_ident(tok(*i)) {
        prefix.push(tok(*i).to_string());
        *i += 1;
        if tok(*i) != "::" {
            return vec![prefix];
        }
        *i += 1;
    }
    if tok(*i) == "*" {
        *i += 1
    }
    if tok(*i) != "{" {
        return vec![prefix];
    }
    *i += 1;
    let mut out = Vec::new();
    loop {
        let before = *i;
        out.extend(
            use_tree(t, i)
                .into_iter()
                .map(|p| [prefix.clone(), p].concat()),
        );
        if tok(*i) == "as" {
            *i += 2
        } // an alias is not a module
        if tok(*i) == "," {
            *i += 1
        }
        if tok(*i) == "}" {
            *i += 1;
            break;
        }
        if *i == before {
            break;
        } // malformed: stop rather than loop
    }
    out
}

/// A `mod x;` (own_file) or inline `mod x { … }`, by its module path.
#[derive(Debug, PartialEq)]
struct Decl {
    path: Vec<String>,
    own_file: bool,
    test: bool,
}

/// A `crate::…` or `super::…` path: the module it is written in, what it names, where, as written.
#[derive(Debug)]
struct Ref {
    from: Vec<String>,
    target: Vec<String>,
    line: usize,
    text: String,
}

#[derive(Debug, Default)]
struct FileScan {
    mods: Vec<Decl>,
    refs: Vec<Ref>,
    root_uses: Vec<Vec<String>>,
}

/// The module declarations and references of the file of module `module` ([] = the crate root).
fn scan_file(src: &str, module: &[String]) -> FileScan {
    let t = tokens(&strip(src));
    let tok = |k: usize| t.get(k).map_or("", |x| x.0.as_str());
    let mut scan = FileScan::default();
    // `here`: the module at the current token, inline `mod x { }` included; `open`: the brace
    // depths those blocks opened at; `cfg_test`: a `#[cfg(test)]` waits for its item.
    let (mut here, mut open, mut depth, mut cfg_test) = (module.to_vec(), Vec::new(), 0, false);
    let mut i = 0;
    while i < t.len() {
        match tok(i) {
            "#" if (1..6)
                .map(|k| tok(i + k))
                .eq(["[", "cfg", "(", "test", ")"]) =>
            {
                cfg_test = true
            }
            ";" => cfg_test = false,
            "{" => (depth, cfg_test) = (depth + 1, false),
            "}" => {
                (depth, cfg_test) = (depth - 1, false);
                if open.last() == Some(&depth) {
                    open.pop();
                    here.pop();
                }
            }
            "mod" if is_ident(tok(i + 1)) && matches!(tok(i + 2), ";" | "{") => {
                let path = [here.clone(), vec![tok(i + 1).to_string()]].concat();
                scan.mods.push(Decl {
                    path: path.clone(),
                    own_file: tok(i + 2) == ";",
                    test: cfg_test,
                });
                if tok(i + 2) == "{" {
                    (here, open) = (path, [open, vec![depth]].concat())
                }
            }
            "use" if here.is_empty() => {
                // the crate root's imports: `crate::Item` may name one
                let paths = use_tree(&t, &mut (i + 1)).into_iter();
                scan.root_uses.extend(paths.map(|p| {
                    p.into_iter()
                        .skip_while(|s| s == "crate" || s == "self")
                        .collect()
                }));
            }
            word @ ("crate" | "super") if tok(i + 1) == "::" => {
                let (line, mut j, mut base) = (t[i].1, i + 2, here.clone());
                if word == "crate" {
                    base.clear()
                } else {
                    base.pop();
                }
                while tok(j) == "super" && tok(j + 1) == "::" {
                    base.pop();
                    j += 2
                }
                let written: String = t[i..j].iter().map(|x| x.0.as_str()).collect();
                for p in use_tree(&t, &mut j) {
                    let target = [
                        base.clone(),
                        p.into_iter().filter(|s| s != "self").collect(),
                    ]
                    .concat();
                    let text = format!("{written}{}", target[base.len()..].join("::"));
                    scan.refs.push(Ref {
                        from: here.clone(),
                        target,
                        line,
                        text,
                    });
                }
                i = j;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    scan
}

/// The dependencies among the children of one module; each edge keeps its first reference.
#[derive(Debug, Default)]
struct Graph {
    nodes: BTreeSet<String>,
    edges: BTreeMap<(String, String), String>,
}

/// Per module path ([] = the crate root, whose children are the top-level modules): its graph.
type Graphs = BTreeMap<Vec<String>, Graph>;

/// The module graphs of the crate rooted at `root_file`, and the declared modules without a file.
/// `read` gives a file's text if the file exists; paths are shown relative to `base`.
fn module_graphs(
    root_file: &Path,
    base: &Path,
    read: &dyn Fn(&Path) -> Option<String>,
) -> (Graphs, Vec<String>) {
    let show = |p: &Path| p.strip_prefix(base).unwrap_or(p).display().to_string();
    let (mut graphs, mut problems, mut files) = (Graphs::new(), Vec::new(), Vec::new());
    let (mut modules, mut tests) = (BTreeSet::new(), BTreeSet::new());
    let mut queue = VecDeque::from([(root_file.to_path_buf(), Vec::new())]);
    while let Some((file, module)) = queue.pop_front() {
        let Some(src) = read(&file) else {
            problems.push(format!("cannot read {}", show(&file)));
            continue;
        };
        let scan = scan_file(&src, &module);
        // The children of lib.rs, main.rs and x/mod.rs sit next to it, those of x.rs in x/.
        let dir = match file.parent() {
            Some(p) if module.is_empty() || file.ends_with("mod.rs") => p.to_path_buf(),
            _ => file.with_extension(""),
        };
        for m in &scan.mods {
            let (parent, name) = (&m.path[..m.path.len() - 1], &m.path[m.path.len() - 1]);
            modules.insert(m.path.clone());
            if m.test {
                tests.insert(m.path.clone());
            } else {
                graphs
                    .entry(parent.to_vec())
                    .or_default()
                    .nodes
                    .insert(name.clone());
            }
            if !m.own_file {
                continue;
            }
            let d = m.path[module.len()..]
                .iter()
                .fold(dir.clone(), |d, s| d.join(s)); // inline mods nest too
            match [d.with_extension("rs"), d.join("mod.rs")]
                .into_iter()
                .find(|f| read(f).is_some())
            {
                Some(f) => queue.push_back((f, m.path.clone())),
                None => problems.push(format!(
                    "{}: `mod {name};` has neither {name}.rs nor {name}/mod.rs \
                    (#[path] is not supported)",
                    show(&file)
                )),
            }
        }
        files.push((show(&file), scan));
    }
    // `crate::StudyFile`, re-exported by the root's `pub use study::StudyFile;`, names `study`.
    let reexports: BTreeMap<&String, &Vec<String>> = files
        .first()
        .into_iter()
        .flat_map(|f| &f.1.root_uses)
        .filter(|p| p.len() > 1 && modules.contains(&p[..1]))
        .map(|p| (&p[p.len() - 1], p))
        .collect();
    for (file, scan) in &files {
        for r in &scan.refs {
            if !COUNT_TEST_CODE && (1..=r.from.len()).any(|k| tests.contains(&r.from[..k])) {
                continue;
            }
            let mut target = r.target.clone();
            let item = target
                .first()
                .filter(|m| !modules.contains(&[m.to_string()][..]));
            if let Some(path) = item.and_then(|m| reexports.get(m)) {
                target.splice(0..1, path.iter().cloned());
            }
            // The edge belongs to the graph of the deepest module that holds both ends.
            let k = r
                .from
                .iter()
                .zip(&target)
                .take_while(|(a, b)| a == b)
                .count();
            if k < r.from.len()
                && k < target.len()
                && modules.contains(&target[..=k])
                && !tests.contains(&target[..=k])
            {
                let edges = &mut graphs.entry(target[..k].to_vec()).or_default().edges;
                let example = || format!("{file}:{}: {}", r.line, r.text);
                edges
                    .entry((r.from[k].clone(), target[k].clone()))
                    .or_insert_with(example);
            }
        }
    }
    (graphs, problems)
}

/// Every cycle of `g`: its strongly connected components of two or more modules, sorted. The
/// graphs are small, so a component is plainly "what v reaches that also reaches v" (by DFS).
fn cycles(g: &Graph) -> Vec<Vec<String>> {
    let reach = |from: &String| {
        let (mut seen, mut todo) = (BTreeSet::new(), vec![from]);
        while let Some(v) = todo.pop() {
            for (_, w) in g.edges.keys().filter(|e| &e.0 == v) {
                if seen.insert(w) {
                    todo.push(w)
                }
            }
        }
        seen
    };
    let reach: BTreeMap<&String, BTreeSet<&String>> =
        g.edges.keys().map(|e| (&e.0, reach(&e.0))).collect();
    let back = |w: &String, v: &String| reach.get(w).is_some_and(|r| r.contains(v));
    let sccs: BTreeSet<Vec<String>> = reach
        .iter()
        .filter(|(v, r)| r.contains(**v))
        .map(|(v, r)| {
            r.iter()
                .filter(|w| back(w, v))
                .map(|w| w.to_string())
                .collect()
        })
        .collect();
    sccs.into_iter().collect()
}

/// One message per cycle of `g`: its modules, then every edge inside it with its first reference.
fn cycle_report(label: &str, g: &Graph) -> Vec<String> {
    let report = |scc: &Vec<String>| {
        let inside = g
            .edges
            .iter()
            .filter(|(e, _)| scc.contains(&e.0) && scc.contains(&e.1));
        let edges: String = inside
            .map(|((a, b), at)| format!("\n    {a} -> {b}    {at}"))
            .collect();
        format!(
            "{label}: cycle of {} modules {{{}}}:{edges}",
            scc.len(),
            scc.join(", ")
        )
    };
    cycles(g).iter().map(report).collect()
}

/// `label: a -> {b, c}`, one line per module.
fn render(label: &str, g: &Graph) -> Vec<String> {
    let mut deps: BTreeMap<&String, Vec<&str>> = g.nodes.iter().map(|n| (n, Vec::new())).collect();
    for (a, b) in g.edges.keys() {
        deps.entry(a).or_default().push(b)
    }
    deps.iter()
        .map(|(n, d)| format!("{label}: {n} -> {{{}}}", d.join(", ")))
        .collect()
}

// ------------------------------------------------------------------------ the checks

#[test]
fn crates_depend_only_on_lower_layers() {
    let root = workspace_root();
    let manifests: Vec<Manifest> = manifests(&root).into_iter().map(|(_, m)| m).collect();
    assert!(
        !manifests.is_empty(),
        "no crates/*/Cargo.toml under {}",
        root.display()
    );
    let violations = layering_violations(&manifests);
    assert!(
        violations.is_empty(),
        "crate layering violated:\n  {}",
        violations.join("\n  ")
    );
    for m in &manifests {
        eprintln!("layer {}: {}", layer(&m.name).unwrap_or_default(), m.name)
    }
}

#[test]
fn no_module_cycles() {
    let root = workspace_root();
    let (mut problems, mut doc) = (Vec::new(), Vec::new());
    for (dir, manifest) in manifests(&root) {
        let roots: Vec<PathBuf> = ["src/lib.rs", "src/main.rs"]
            .map(|f| dir.join(f))
            .into_iter()
            .filter(|f| f.is_file())
            .collect();
        for root_file in &roots {
            let bin = if roots.len() > 1 && root_file.ends_with("main.rs") {
                " (bin)"
            } else {
                ""
            };
            let (graphs, missing) =
                module_graphs(root_file, &root, &|p| fs::read_to_string(p).ok());
            problems.extend(missing);
            for (parent, g) in &graphs {
                let inner = if parent.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", parent.join("::"))
                };
                let label = format!("{}{bin}{inner}", manifest.name);
                problems.extend(cycle_report(&label, g));
                if parent.is_empty() || !g.edges.is_empty() {
                    doc.extend(render(&label, g))
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "module cycles (break each: move what both sides need into a lower module, \
        or invert an edge):\n{}",
        problems.join("\n")
    );
    for line in doc {
        eprintln!("{line}")
    }
}

// ------------------------------------------------------------------------ tests of the checker

#[test]
fn checker_reports_every_cycle() {
    let mut g = Graph::default();
    for (a, b) in [
        ("a", "b"),
        ("b", "c"),
        ("c", "a"),
        ("c", "d"),
        ("d", "e"),
        ("e", "d"),
        ("e", "f"),
    ] {
        g.nodes.extend([a.to_string(), b.to_string()]);
        g.edges
            .insert((a.into(), b.into()), format!("x.rs:1: crate::{b}"));
    }
    assert_eq!(cycles(&g), [vec!["a", "b", "c"], vec!["d", "e"]]);
    let want = "demo: cycle of 2 modules {d, e}:\n    d -> e    x.rs:1: crate::e\n    e -> d    x.rs:1: crate::d";
    assert_eq!(cycle_report("demo", &g)[1], want);
    g.edges
        .retain(|(a, b), _| (a.as_str(), b.as_str()) != ("c", "a") && a != "e");
    assert!(cycles(&g).is_empty());
}

#[test]
fn checker_reads_code_not_comments_or_strings() {
    let src = "use crate::{plan::{Job, Plan as P}, seed::*, self};\n// crate::no\n/* /* crate::no */ crate::no */\n\
        fn f<'a>(x: &'a str) -> char { let _ = (\"crate::no\", r#\"crate::\"no\"#); '\"' }\n\
        const C: char = '\\''; fn g() { super::summary::Row::new(); crate::run::go::<u8>(); }\n\
        #[cfg(test)]\nmod tests { use super::*; fn h() { super::peaks(); } }";
    let scan = scan_file(src, &["simulate".to_string(), "peaks".to_string()]);
    let got: Vec<(String, usize)> = scan
        .refs
        .iter()
        .map(|r| (r.target.join("::"), r.line))
        .collect();
    let want = [
        ("plan::Job", 1),
        ("plan::Plan", 1),
        ("seed", 1),
        ("", 1),
        ("simulate::summary::Row::new", 5),
        ("run::go", 5),
        ("simulate::peaks", 7),
        ("simulate::peaks::peaks", 7),
    ];
    assert_eq!(got, want.map(|(p, l)| (p.to_string(), l)));
    assert_eq!(scan.refs[4].text, "super::summary::Row::new");
    let tests = ["simulate", "peaks", "tests"].map(String::from).to_vec();
    assert_eq!(
        scan.mods,
        [Decl {
            path: tests,
            own_file: false,
            test: true
        }]
    );
}

#[test]
fn checker_builds_graphs_of_a_fake_crate() {
    let files = BTreeMap::from([
        ("src/lib.rs", "mod a; pub mod b; mod c; pub use b::Thing;"),
        (
            "src/a.rs",
            "mod x; pub(crate) mod y; use crate::b::Thing;\n#[cfg(test)]\nmod tests { use crate::c::C; }",
        ),
        ("src/a/x.rs", "use super::y::Y;"),
        ("src/a/y.rs", "pub struct Y(crate::a::x::X);"),
        (
            "src/b/mod.rs",
            "mod inner; use crate::c::C; use self::inner::I;",
        ),
        ("src/b/inner.rs", "use crate::Thing;"),
        ("src/c.rs", "fn f() -> crate::Thing { todo!() }"),
    ]);
    let read = |p: &Path| files.get(p.to_str()?).map(|s| s.to_string());
    let (graphs, missing) = module_graphs(Path::new("src/lib.rs"), Path::new(""), &read);
    assert!(missing.is_empty(), "{missing:?}");
    let top = &graphs[&Vec::new()];
    assert_eq!(
        render("fake", top),
        ["fake: a -> {b}", "fake: b -> {c}", "fake: c -> {b}"]
    );
    let want = "fake: cycle of 2 modules {b, c}:\n    b -> c    src/b/mod.rs:1: crate::c::C\n    c -> b    src/c.rs:1: crate::Thing";
    assert_eq!(cycle_report("fake", top), [want]);
    assert_eq!(cycles(&graphs[&vec!["a".to_string()]]), [vec!["x", "y"]]);
    assert!(graphs[&vec!["b".to_string()]].edges.is_empty());
    let lone = |p: &Path| (p == Path::new("src/lib.rs")).then(|| "mod gone;".to_string());
    let (_, missing) = module_graphs(Path::new("src/lib.rs"), Path::new(""), &lone);
    assert_eq!(
        missing,
        ["src/lib.rs: `mod gone;` has neither gone.rs nor gone/mod.rs (#[path] is not supported)"]
    );
}

#[test]
fn checker_reports_layering_violations() {
    let m = |name: &str, deps: &str| {
        parse_manifest(
            &format!("{name}/Cargo.toml"),
            &format!("[package]\nname = \"{name}\"\n{deps}"),
        )
    };
    let manifests = [
        m(
            "rollsweep-model",
            "[dependencies]\nrollsweep-road.workspace = true\n[dev-dependencies]\nrollsweep-study = \"1\"",
        ),
        m(
            "rollsweep-road",
            "[dev-dependencies]\nrollsweep = \"1\"\n[target.'cfg(unix)'.dependencies]\nrollsweep-model = \"1\"",
        ),
        m(
            "rollsweep-analysis",
            "[dependencies.cl]\npackage = \"rollsweep-cluster\"\n[dependencies]\nrollsweep-study.workspace = true",
        ),
        m(
            "rollsweep",
            "[dependencies]\nrollsweep-analysis = { path = \"a\", features = [\"x\"] }\n[dev-dependencies]\nrollsweep-py = \"1\"",
        ),
        m(
            "rollsweep-extra",
            "[dependencies]\nrollsweep-model.workspace = true",
        ),
    ];
    let rule = "a crate depends only on strictly lower layers";
    assert_eq!(layering_violations(&manifests), [
        format!("rollsweep-model/Cargo.toml:4: rollsweep-model (layer 0) -> rollsweep-road (layer 0): {rule}"),
        "rollsweep-road/Cargo.toml:4: rollsweep-road (layer 0) -> rollsweep (dev) (layer 3): dev-dependencies must not \
            reach up into a front end".to_string(),
        format!("rollsweep-road/Cargo.toml:6: rollsweep-road (layer 0) -> rollsweep-model (layer 0): {rule}"),
        format!("rollsweep-analysis/Cargo.toml:3: rollsweep-analysis (layer 2) -> rollsweep-cluster (layer 2): {rule}"),
        "rollsweep-extra/Cargo.toml: crate `rollsweep-extra` is not in the layer table: add it to LAYERS in \
            tests/architecture.rs with a reason".to_string(),
    ]);
}
