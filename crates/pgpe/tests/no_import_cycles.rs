//! No file of a crate imports another file of the same crate in a circle.
//!
//! For each crate of the workspace (`pgpe`, `pgpe-envs`, `pgpe-cli`, `pgpe-bbob`) the test reads every
//! `src/**/*.rs`, maps it to its module path (`src/a/b.rs` and `src/a/b/mod.rs` are `a::b`,
//! `src/lib.rs` or `src/main.rs` the crate root), and builds the graph module → module it
//! uses. A use is a `use` declaration or a path in code that starts with `crate::`,
//! `super::` or `self::` (or a `use` of a child module by its plain name). Each path is
//! resolved to the module that defines the item: to the longest existing module prefix
//! (`crate::a::b::Item` is a use of `a::b`, `crate::a::Item` of `a`), following
//! re-exports (`pub use`) on the way, so `crate::Result` is a use of the module that
//! defines `Result`, not of the crate root that re-exports it. What is not a use edge:
//! a `mod child` declaration, a `pub use` (a re-export passes a name on, it uses
//! nothing), a use of the module itself, and test-only code (`#[cfg(test)]` items and the
//! files they declare). Comments, doc comments and string literals are skipped.
//!
//! The graph must have no cycle; a failure prints every strongly connected group of
//! modules, its cycles, and where each import between two of its modules is written.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module path inside a crate (`["strategy", "pgpe"]`; the crate root is empty).
type ModPath = Vec<String>;

/// Where an import is written: file, line and the path as written.
#[derive(Clone, Debug, PartialEq)]
struct Site {
    file: String,
    line: usize,
    path: String,
}

/// Module → module it uses → the first place that use is written.
type Graph = BTreeMap<String, BTreeMap<String, Site>>;

/// The display name of a module path (`crate` for the root).
fn name(m: &[String]) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

// ---------------------------------------------------------------- lexing

/// `src` with comments, string and character literals blanked out (newlines kept).
fn strip(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let blank = |out: &mut String, s: &[char]| {
        out.extend(s.iter().map(|&ch| if ch == '\n' { '\n' } else { ' ' }))
    };
    let mut i = 0;
    while i < c.len() {
        let prev_ident = i > 0 && ident(c[i - 1]);
        let at = |i: usize, k: usize| c.get(i + k).copied();
        let start = i;
        if c[i] == '/' && at(i, 1) == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && at(i, 1) == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && at(i, 1) == Some('*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && at(i, 1) == Some('/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if !prev_ident && raw_string_start(&c[i..]).is_some() {
            let (open, hashes) = raw_string_start(&c[i..]).unwrap();
            i += open;
            while i < c.len()
                && !(c[i] == '"'
                    && c[i + 1..]
                        .iter()
                        .take(hashes)
                        .filter(|&&h| h == '#')
                        .count()
                        == hashes)
            {
                i += 1;
            }
            i = (i + 1 + hashes).min(c.len());
        } else if c[i] == '"' {
            i += 1;
            while i < c.len() && c[i] != '"' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
        } else if c[i] == '\'' && (at(i, 1) == Some('\\') || at(i, 2) == Some('\'')) {
            i += 2;
            while i < c.len() && c[i] != '\'' {
                i += 1;
            }
            i += 1;
        } else {
            out.push(c[i]);
            i += 1;
            continue;
        }
        blank(&mut out, &c[start..i.min(c.len())]);
    }
    out
}

/// If `c` starts a raw string (`r"`, `r#"`, `br##"`, …): the length of its opening and
/// the number of `#`.
fn raw_string_start(c: &[char]) -> Option<(usize, usize)> {
    let skip = match c {
        ['r', ..] => 1,
        ['b' | 'c', 'r', ..] => 2,
        _ => return None,
    };
    let hashes = c[skip..].iter().take_while(|&&h| h == '#').count();
    (c.get(skip + hashes) == Some(&'"')).then_some((skip + hashes + 1, hashes))
}

/// A token and its line (1-based).
#[derive(Clone, Debug)]
struct Tok {
    text: String,
    line: usize,
}

/// Identifiers (and numbers), `::` and single punctuation characters of stripped source.
fn tokens(src: &str) -> Vec<Tok> {
    let c: Vec<char> = strip(src).chars().collect();
    let mut toks = Vec::new();
    let (mut i, mut line) = (0, 1);
    while i < c.len() {
        let ch = c[i];
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() || ch == '\'' {
            i += 1; // a lifetime's quote: the name follows as an identifier
        } else if ch.is_alphanumeric() || ch == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            toks.push(Tok {
                text: c[start..i].iter().collect(),
                line,
            });
        } else if ch == ':' && c.get(i + 1) == Some(&':') {
            toks.push(Tok {
                text: "::".into(),
                line,
            });
            i += 2;
        } else {
            toks.push(Tok {
                text: ch.to_string(),
                line,
            });
            i += 1;
        }
    }
    toks
}

// ---------------------------------------------------------------- parsing

/// A path as written in module `module`, not yet resolved.
#[derive(Clone, Debug)]
struct RawPath {
    module: ModPath,
    segs: Vec<String>,
    line: usize,
}

/// What one file says: the paths it uses, the names its `use` declarations bind, the
/// inline modules it opens and the child modules it declares only for tests.
#[derive(Default, Debug)]
struct Facts {
    uses: Vec<RawPath>,
    /// (name bound, path it stands for); `None` for a glob import.
    bindings: Vec<(Option<String>, RawPath)>,
    inline: Vec<ModPath>,
    test_only: Vec<ModPath>,
}

struct Parser<'a> {
    toks: &'a [Tok],
    i: usize,
}

impl Parser<'_> {
    fn at(&self, k: usize) -> &str {
        self.toks.get(self.i + k).map_or("", |t| t.text.as_str())
    }

    fn line(&self) -> usize {
        self.toks.get(self.i).map_or(0, |t| t.line)
    }

    /// Walks the items of `module` until the end or the `}` that closes it.
    fn items(&mut self, module: &ModPath, facts: &mut Facts, braced: bool) {
        let mut depth = 0usize;
        let mut test_item = false;
        while self.i < self.toks.len() {
            let tok = self.at(0).to_string();
            if tok == "#" {
                let inner = self.at(1) == "!";
                let open = self.i + 1 + inner as usize;
                let close = self.matching(open);
                let attr: Vec<&str> = self.toks[open + 1..close]
                    .iter()
                    .map(|t| t.text.as_str())
                    .collect();
                test_item |= attr == ["cfg", "(", "test", ")"];
                self.i = close + 1;
                continue;
            }
            if test_item {
                self.skip_item(module, facts);
                test_item = false;
                continue;
            }
            let prev = if self.i > 0 {
                self.toks[self.i - 1].text.as_str()
            } else {
                ""
            };
            match tok.as_str() {
                "{" => depth += 1,
                "}" if depth == 0 && braced => {
                    self.i += 1;
                    return;
                }
                "}" => depth = depth.saturating_sub(1),
                "mod" if self.at(2) == "{" => {
                    let mut inner = module.clone();
                    inner.push(self.at(1).to_string());
                    facts.inline.push(inner.clone());
                    self.i += 3;
                    self.items(&inner, facts, true);
                    continue;
                }
                "use" => {
                    self.i += 1;
                    self.use_decl(module, facts, self.is_pub_use());
                    continue;
                }
                "crate" | "super" | "self" if self.at(1) == "::" && prev != "::" && prev != "$" => {
                    let line = self.line();
                    let mut segs = Vec::new();
                    while self.at(1) == "::" && is_ident(self.at(2)) {
                        segs.push(self.at(0).to_string());
                        self.i += 2;
                    }
                    segs.push(self.at(0).to_string());
                    facts.uses.push(RawPath {
                        module: module.clone(),
                        segs,
                        line,
                    });
                }
                _ => {}
            }
            self.i += 1;
        }
    }

    /// Whether the `use` just consumed is preceded by `pub` or `pub(…)`.
    fn is_pub_use(&self) -> bool {
        let before = |k: usize| {
            self.i
                .checked_sub(k)
                .map_or("", |j| self.toks[j].text.as_str())
        };
        if before(2) == "pub" {
            return true;
        }
        if before(2) != ")" {
            return false;
        }
        let mut j = self.i - 2;
        while j > 0 && self.toks[j].text != "(" {
            j -= 1;
        }
        j > 0 && self.toks[j - 1].text == "pub"
    }

    /// The index of the bracket closing the one at `open`.
    fn matching(&self, open: usize) -> usize {
        let mut depth = 0;
        for (j, t) in self.toks.iter().enumerate().skip(open) {
            match t.text.as_str() {
                "(" | "[" | "{" => depth += 1,
                ")" | "]" | "}" => {
                    depth -= 1;
                    if depth == 0 {
                        return j;
                    }
                }
                _ => {}
            }
        }
        self.toks.len().saturating_sub(1)
    }

    /// Skips one item (up to its `;` or its closing `}`); a `mod name;` is a test-only file.
    fn skip_item(&mut self, module: &ModPath, facts: &mut Facts) {
        if self.at(0) == "mod" && self.at(2) == ";" {
            let mut child = module.clone();
            child.push(self.at(1).to_string());
            facts.test_only.push(child);
        }
        let mut depth = 0;
        while self.i < self.toks.len() {
            let t = self.at(0).to_string();
            self.i += 1;
            match t.as_str() {
                "(" | "[" | "{" => depth += 1,
                ")" | "]" => depth -= 1,
                "}" => {
                    depth -= 1;
                    if depth == 0 {
                        return;
                    }
                }
                ";" if depth == 0 => return,
                _ => {}
            }
        }
    }

    /// A `use` tree up to its `;`: pub ones bind names (re-exports), the others also use.
    fn use_decl(&mut self, module: &ModPath, facts: &mut Facts, public: bool) {
        let line = self.line();
        let mut leaves = Vec::new();
        self.use_tree(Vec::new(), &mut leaves);
        while self.i < self.toks.len() && self.at(0) != ";" {
            self.i += 1;
        }
        for (bound, segs) in leaves {
            let raw = RawPath {
                module: module.clone(),
                segs,
                line,
            };
            if !public {
                facts.uses.push(raw.clone());
            }
            facts.bindings.push((bound, raw));
        }
    }

    fn use_tree(&mut self, prefix: Vec<String>, out: &mut Vec<(Option<String>, Vec<String>)>) {
        match self.at(0) {
            "{" => {
                self.i += 1;
                while self.i < self.toks.len() && self.at(0) != "}" {
                    if self.at(0) == "," {
                        self.i += 1;
                    } else {
                        self.use_tree(prefix.clone(), out);
                    }
                }
                self.i += 1;
            }
            "*" => {
                self.i += 1;
                out.push((None, prefix));
            }
            "::" => {
                self.i += 1;
                self.use_tree(prefix, out);
            }
            seg if is_ident(seg) => {
                let seg = seg.to_string();
                self.i += 1;
                let path = if seg == "self" && !prefix.is_empty() && self.at(0) != "::" {
                    prefix
                } else {
                    let mut p = prefix;
                    p.push(seg);
                    p
                };
                if self.at(0) == "::" {
                    self.i += 1;
                    return self.use_tree(path, out);
                }
                let mut bound = path.last().cloned();
                if self.at(0) == "as" {
                    bound = Some(self.at(1).to_string());
                    self.i += 2;
                }
                out.push((bound, path));
            }
            _ => self.i += 1, // not a use tree: skip the token
        }
    }
}

fn is_ident(s: &str) -> bool {
    s.chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
}

// ---------------------------------------------------------------- resolution

/// One source file: its module path, a name for reports, its text.
struct SourceFile {
    module: ModPath,
    label: String,
    text: String,
}

/// Everything known about one crate's modules and the names they bind.
struct Crate {
    files: BTreeSet<ModPath>,
    modules: BTreeSet<ModPath>,
    bindings: BTreeMap<ModPath, BTreeMap<String, ModPath>>,
    globs: BTreeMap<ModPath, Vec<ModPath>>,
}

impl Crate {
    /// The absolute path `raw` names, or `None` for a path outside the crate.
    fn absolute(&self, raw: &RawPath) -> Option<ModPath> {
        let mut segs = raw.segs.iter().peekable();
        let mut base = match segs.peek().map(|s| s.as_str()) {
            Some("crate") => {
                segs.next();
                Vec::new()
            }
            Some("super") => {
                let mut m = raw.module.clone();
                while segs.peek().is_some_and(|s| *s == "super") {
                    segs.next();
                    m.pop()?;
                }
                m
            }
            Some("self") => {
                segs.next();
                raw.module.clone()
            }
            Some(first) => {
                let mut child = raw.module.clone();
                child.push(first.to_string());
                if !self.modules.contains(&child) {
                    return None; // another crate (std, serde, …)
                }
                raw.module.clone()
            }
            None => return None,
        };
        base.extend(segs.cloned());
        Some(base)
    }

    /// The file module that defines what `path` (absolute) names, following re-exports.
    fn target(&self, path: &[String], depth: usize) -> ModPath {
        let mut cur: ModPath = Vec::new();
        for (i, seg) in path.iter().enumerate() {
            let mut next = cur.clone();
            next.push(seg.clone());
            if self.modules.contains(&next) {
                cur = next;
                continue;
            }
            if depth < 16 {
                let via_glob = self.globs.get(&cur).into_iter().flatten().find(|g| {
                    let mut m = (*g).clone();
                    m.push(seg.clone());
                    self.modules.contains(&m)
                        || self.bindings.get(*g).is_some_and(|b| b.contains_key(seg))
                });
                let bound = self.bindings.get(&cur).and_then(|b| b.get(seg)).cloned();
                let redirect = match (bound, via_glob) {
                    (Some(to), _) => Some((to, i + 1)),
                    (None, Some(g)) => Some((g.clone(), i)),
                    (None, None) => None,
                };
                if let Some((mut to, from)) = redirect {
                    to.extend(path[from..].iter().cloned());
                    return self.target(&to, depth + 1);
                }
            }
            break;
        }
        // an item of an inline module belongs to the file around it
        while !self.files.contains(&cur) {
            cur.pop();
        }
        cur
    }
}

/// The module graph of one crate's files.
fn graph(sources: &[SourceFile]) -> Graph {
    let facts: Vec<Facts> = sources
        .iter()
        .map(|f| {
            let toks = tokens(&f.text);
            let mut facts = Facts::default();
            Parser { toks: &toks, i: 0 }.items(&f.module, &mut facts, false);
            facts
        })
        .collect();
    let test_only: Vec<&ModPath> = facts.iter().flat_map(|f| &f.test_only).collect();
    let built = |m: &ModPath| !test_only.iter().any(|t| m.starts_with(t));
    let files: BTreeSet<ModPath> = sources
        .iter()
        .map(|f| f.module.clone())
        .filter(built)
        .collect();
    let mut krate = Crate {
        modules: files
            .iter()
            .cloned()
            .chain(facts.iter().flat_map(|f| f.inline.clone()))
            .collect(),
        files,
        bindings: BTreeMap::new(),
        globs: BTreeMap::new(),
    };
    let mut resolved_bindings = Vec::new();
    for (raw, bound) in facts
        .iter()
        .flat_map(|f| f.bindings.iter().map(|(b, r)| (r, b)))
    {
        if let Some(abs) = krate.absolute(raw) {
            resolved_bindings.push((raw.module.clone(), bound.clone(), abs));
        }
    }
    for (module, bound, abs) in resolved_bindings {
        match bound {
            Some(name) => krate.bindings.entry(module).or_default().insert(name, abs),
            None => {
                krate.globs.entry(module).or_default().push(abs);
                None
            }
        };
    }
    let mut g = Graph::new();
    for (file, facts) in sources.iter().zip(&facts) {
        if !krate.files.contains(&file.module) {
            continue;
        }
        let from = g.entry(name(&file.module)).or_default();
        for raw in &facts.uses {
            let Some(abs) = krate.absolute(raw) else {
                continue;
            };
            let to = krate.target(&abs, 0);
            if to != file.module {
                let site = Site {
                    file: file.label.clone(),
                    line: raw.line,
                    path: raw.segs.join("::"),
                };
                from.entry(name(&to)).or_insert(site);
            }
        }
    }
    g
}

// ---------------------------------------------------------------- cycles

/// The strongly connected groups of more than one module (Tarjan), each sorted, in order.
fn cyclic_groups(g: &Graph) -> Vec<Vec<String>> {
    struct State<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        groups: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        for w in s.g.get(v).into_iter().flat_map(|e| e.keys()) {
            let w = w.as_str();
            if !s.index.contains_key(w) {
                visit(s, w);
                s.low.insert(v, s.low[v].min(s.low[w]));
            } else if s.stack.contains(&w) {
                s.low.insert(v, s.low[v].min(s.index[w]));
            }
        }
        if s.low[v] == s.index[v] {
            let at = s.stack.iter().rposition(|&x| x == v).unwrap();
            let mut group: Vec<String> = s.stack.drain(at..).map(String::from).collect();
            if group.len() > 1 {
                group.sort();
                s.groups.push(group);
            }
        }
    }
    let mut s = State {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        groups: Vec::new(),
    };
    for v in g.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.groups.sort();
    s.groups
}

/// The elementary cycles inside `group`, each from its smallest module (at both ends), in
/// order; at most `limit`.
fn cycles_in(g: &Graph, group: &[String], limit: usize) -> Vec<Vec<String>> {
    fn extend(
        g: &Graph,
        group: &[String],
        path: &mut Vec<String>,
        out: &mut Vec<Vec<String>>,
        limit: usize,
    ) {
        let last = path.last().unwrap().clone();
        for w in g.get(&last).into_iter().flat_map(|e| e.keys()) {
            if out.len() >= limit {
                return;
            }
            if *w == path[0] {
                let mut cycle = path.clone();
                cycle.push(w.clone());
                out.push(cycle);
            } else if group.contains(w) && *w > path[0] && !path.contains(w) {
                path.push(w.clone());
                extend(g, group, path, out, limit);
                path.pop();
            }
        }
    }
    let mut out = Vec::new();
    for start in group {
        extend(g, group, &mut vec![start.clone()], &mut out, limit);
    }
    out.sort_by_key(|c| (c.len(), c.clone()));
    out
}

/// One paragraph per cyclic group: its modules, its cycles (shortest first), and where
/// each import between two of its modules is written.
fn report(g: &Graph) -> Vec<String> {
    cyclic_groups(g)
        .iter()
        .map(|group| {
            let mut text = format!("modules {{{}}}", group.join(", "));
            for cycle in cycles_in(g, group, 20) {
                text += &format!("\n  cycle: {}", cycle.join(" → "));
            }
            for from in group {
                for (to, site) in g[from].iter().filter(|(to, _)| group.contains(to)) {
                    text += &format!(
                        "\n    {}:{}: {from} → {to} (`{}`)",
                        site.file, site.line, site.path
                    );
                }
            }
            text
        })
        .collect()
}

// ---------------------------------------------------------------- the crates

/// Every `src/**/*.rs` of the crate in `dir`, with its module path.
fn crate_sources(dir: &Path) -> Vec<SourceFile> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let src = dir.join("src");
    let mut paths = Vec::new();
    walk(&src, &mut paths);
    paths.sort();
    let has_lib = src.join("lib.rs").exists();
    paths
        .into_iter()
        .filter_map(|p| {
            let rel = p.strip_prefix(&src).unwrap();
            let mut module: ModPath = rel
                .iter()
                .map(|s| s.to_string_lossy().into_owned())
                .collect();
            let last = module.pop().unwrap();
            match last.as_str() {
                "mod.rs" => {}
                "lib.rs" if module.is_empty() => {}
                "main.rs" if module.is_empty() && !has_lib => {}
                "main.rs" if module.is_empty() => return None, // a binary beside the library
                _ => module.push(last.trim_end_matches(".rs").to_string()),
            }
            if module.first().is_some_and(|m| m == "bin") {
                return None; // separate binaries
            }
            let label = format!(
                "{}/src/{}",
                dir.file_name().unwrap().to_string_lossy(),
                rel.display()
            );
            Some(SourceFile {
                module,
                label,
                text: std::fs::read_to_string(&p).unwrap(),
            })
        })
        .collect()
}

/// The cycles of workspace crate `name` (a sibling of this crate's folder).
fn crate_report(crate_dir: &str) -> Vec<String> {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = here.join("..").join(crate_dir);
    if !dir.exists() && !here.join("../../Cargo.toml").exists() {
        println!("{crate_dir}: not checked outside the workspace (a packaged crate)");
        return Vec::new();
    }
    let sources = crate_sources(&dir);
    assert!(sources.len() > 1, "no sources found in {}", dir.display());
    let g = graph(&sources);
    let edges: usize = g.values().map(BTreeMap::len).sum();
    println!(
        "{crate_dir}: {} files, {edges} import edges between them",
        sources.len()
    );
    report(&g)
}

/// Fails listing every cycle of the crate.
fn assert_no_cycles(crate_dir: &str) {
    let cycles = crate_report(crate_dir);
    assert!(
        cycles.is_empty(),
        "{crate_dir}: {} group(s) of modules importing each other in a circle:\n{}",
        cycles.len(),
        cycles.join("\n")
    );
}

#[test]
fn pgpe_files_import_each_other_without_cycles() {
    assert_no_cycles("pgpe");
}

#[test]
fn pgpe_envs_files_import_each_other_without_cycles() {
    assert_no_cycles("pgpe-envs");
}

#[test]
fn pgpe_cli_files_import_each_other_without_cycles() {
    assert_no_cycles("pgpe-cli");
}

#[test]
fn pgpe_bbob_files_import_each_other_without_cycles() {
    assert_no_cycles("pgpe-bbob");
}

// ---------------------------------------------------------------- the checker itself

fn hand_graph(edges: &[(&str, &str)]) -> Graph {
    let mut g = Graph::new();
    for (from, to) in edges {
        let site = Site {
            file: format!("{from}.rs"),
            line: 1,
            path: format!("crate::{to}"),
        };
        g.entry(from.to_string())
            .or_default()
            .insert(to.to_string(), site);
        g.entry(to.to_string()).or_default();
    }
    g
}

#[test]
fn the_cycle_finder_finds_cycles_and_only_cycles() {
    let acyclic = hand_graph(&[("a", "b"), ("b", "c"), ("a", "c"), ("d", "a")]);
    assert!(cyclic_groups(&acyclic).is_empty());
    assert!(report(&acyclic).is_empty());
    // a → b → c → a with a tail d → a, and a separate pair e ⇄ f
    let g = hand_graph(&[
        ("a", "b"),
        ("b", "c"),
        ("c", "a"),
        ("d", "a"),
        ("e", "f"),
        ("f", "e"),
        ("b", "d2"),
    ]);
    assert_eq!(cyclic_groups(&g), [vec!["a", "b", "c"], vec!["e", "f"]]);
    let text = report(&g);
    assert_eq!(text.len(), 2);
    let first = &text[0];
    assert!(
        first.starts_with("modules {a, b, c}\n  cycle: a → b → c → a\n"),
        "{first}"
    );
    assert!(first.contains("c.rs:1: c → a (`crate::a`)"), "{first}");
    assert!(!first.contains("d2"), "{first}");
    // every elementary cycle: a ⇄ b and a → b → c → a, shortest first
    let two = hand_graph(&[("a", "b"), ("b", "a"), ("b", "c"), ("c", "a")]);
    let group: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
    let all = cycles_in(&two, &group, 10);
    assert_eq!(all, [vec!["a", "b", "a"], vec!["a", "b", "c", "a"]]);
    assert_eq!(cycles_in(&two, &group, 1).len(), 1);
}

fn files(list: &[(&str, &str)]) -> Vec<SourceFile> {
    list.iter()
        .map(|(m, text)| SourceFile {
            module: m
                .split("::")
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect(),
            label: format!("{m}.rs"),
            text: text.to_string(),
        })
        .collect()
}

fn edges(g: &Graph) -> Vec<(String, String)> {
    g.iter()
        .flat_map(|(a, e)| e.keys().map(move |b| (a.clone(), b.clone())))
        .collect()
}

#[test]
fn paths_resolve_to_the_longest_module_through_re_exports() {
    let g = graph(&files(&[
        (
            "",
            "mod a; mod b; pub mod c; pub use b::Thing;\npub mod prelude { pub use crate::b::Beta; }",
        ),
        (
            "a",
            "use crate::{b::{self, Beta}, c::d::Item as Other};\nfn f() { super::Thing::new(); }",
        ),
        (
            "b",
            "pub struct Thing; pub struct Beta;\n// use crate::a; in a comment\nconst S: &str = \"crate::a::x\";",
        ),
        ("c", "pub mod d; pub use self::d::*;"),
        (
            "c::d",
            "use super::super::prelude::Beta; pub struct Item;\n#[cfg(test)]\nmod tests { use crate::b::Beta; }",
        ),
    ]));
    // a → b (twice), a → c::d; crate::Thing is b's; prelude's Beta is b's; the comment,
    // the string and the test module use nothing; c re-exports d (no edge)
    let want = [("a", "b"), ("a", "c::d"), ("c::d", "b")];
    let want: Vec<(String, String)> = want
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    assert_eq!(edges(&g), want);
    assert_eq!(g["a"]["c::d"].line, 1);
    assert!(cyclic_groups(&g).is_empty());
}

#[test]
fn a_circle_of_files_is_found_and_a_test_only_file_is_not() {
    let g = graph(&files(&[
        (
            "",
            "mod config; mod render; mod util;\n#[cfg(test)]\nmod fixtures;",
        ),
        ("config", "use crate::render::draw;\npub struct Config;"),
        (
            "render",
            "pub fn draw() {}\nfn f(c: &crate::config::Config) {}\nuse crate::util::*;",
        ),
        ("util", "pub fn helper() {}"),
        (
            "fixtures",
            "use crate::config::Config; use crate::util::helper;",
        ),
    ]));
    assert_eq!(cyclic_groups(&g), [vec!["config", "render"]]);
    let text = report(&g).join("\n");
    assert!(
        text.contains("render.rs:2: render → config (`crate::config::Config`)"),
        "{text}"
    );
    assert!(!g.contains_key("fixtures") && !g["util"].contains_key("config"));
}

#[test]
fn literals_and_comments_are_blank_and_lifetimes_survive() {
    let s = strip("a /* x /* y */ z */ b 'c' '\\n' r#\"q\"r\"# \"s\\\"t\" // e\nfn f<'a>()");
    let words: Vec<&str> = s.split_whitespace().collect();
    assert_eq!(words, ["a", "b", "fn", "f<'a>()"]);
    assert_eq!(tokens("x\n::y")[1].line, 2);
}
