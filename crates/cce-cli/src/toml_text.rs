//! The TOML text of an experiment as a person writes it: a section for each part of the
//! file (`[task]`, `[task.scenario.nav]`, `[task.scenario.nav.world]`, `[init]`,
//! `[cce]`, ...), and everything deeper inline, so that a functional (J or Z) is one
//! `objective = { ... }` line instead of a dozen nested tables. Inline tables cannot
//! span lines, but arrays in them can: an array of several tables (a reward's cases, a
//! sum's terms) is written one element per line.
//!
//! `cce show` prints this form and every run folder's `config.toml` is written in it; it
//! parses back to the same experiment (tested for every built-in one).

use std::fmt::Write as _;
use toml::{Table, Value};

/// Tables down to this depth are sections (`task.scenario.nav.world` has depth 4);
/// deeper ones are inline.
const SECTION_DEPTH: usize = 4;

/// Keys whose tables are inline at any depth: the functionals.
const INLINE_KEYS: &[&str] = &["objective", "cost"];

/// Spaces per level of a multi-line array.
const INDENT: usize = 4;

/// The text of `table` (a document's root), in the form above.
pub fn to_text(table: &Table) -> String {
    let mut out = String::new();
    section(&mut out, &[], table);
    out
}

/// The table at `path`: its header (when it has keys of its own, or none at all), its
/// inline keys, then its sections.
fn section(out: &mut String, path: &[&str], table: &Table) {
    let is_section =
        |k: &str, v: &Value| v.is_table() && path.len() < SECTION_DEPTH && !INLINE_KEYS.contains(&k);
    let (sections, plain): (Vec<_>, Vec<_>) = table.iter().partition(|(k, v)| is_section(k, v));
    if !path.is_empty() && (!plain.is_empty() || table.is_empty()) {
        if !out.is_empty() {
            out.push('\n');
        }
        let header: Vec<String> = path.iter().map(|k| key(k)).collect();
        let _ = writeln!(out, "[{}]", header.join("."));
    }
    for (k, v) in plain {
        let _ = writeln!(out, "{} = {}", key(k), inline(v, 0));
    }
    for (k, v) in sections {
        if let Value::Table(t) = v {
            let path: Vec<&str> = path.iter().copied().chain([k.as_str()]).collect();
            section(out, &path, t);
        }
    }
}

/// A value inline, for a line indented by `indent` spaces.
fn inline(value: &Value, indent: usize) -> String {
    match value {
        Value::Table(t) if t.is_empty() => "{}".to_string(),
        Value::Table(t) => {
            let entries: Vec<String> =
                t.iter().map(|(k, v)| format!("{} = {}", key(k), inline(v, indent))).collect();
            format!("{{ {} }}", entries.join(", "))
        }
        Value::Array(a) if a.len() > 1 && a.iter().all(Value::is_table) => {
            let inner = indent + INDENT;
            let mut text = String::from("[\n");
            for v in a {
                let _ = writeln!(text, "{:inner$}{},", "", inline(v, inner));
            }
            let _ = write!(text, "{:indent$}]", "");
            text
        }
        Value::Array(a) => {
            let items: Vec<String> = a.iter().map(|v| inline(v, indent)).collect();
            format!("[{}]", items.join(", "))
        }
        scalar => scalar.to_string(),
    }
}

/// A key, bare when TOML allows it, else quoted.
fn key(k: &str) -> String {
    let bare = !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        k.to_string()
    } else {
        Value::String(k.to_string()).to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A nav task with the paper's r1 (two cases) and a scaled cost, written nested.
    const NESTED: &str = r#"
name = "small"
seeds = [0, 1]

[task]
bound = -0.5

[task.scenario.nav]
hidden = [8]

[task.scenario.nav.world]
horizon = 30

[task.scenario.nav.world.goal]
centre = [3.0, 0.0]
radius = 0.5

[task.scenario.nav.objective.sum.reward]
otherwise = 0.0

[[task.scenario.nav.objective.sum.reward.cases]]
[task.scenario.nav.objective.sum.reward.cases.when.in_region]
region = "goal"
[task.scenario.nav.objective.sum.reward.cases.value.constant]
value = 1.0

[[task.scenario.nav.objective.sum.reward.cases]]
[task.scenario.nav.objective.sum.reward.cases.when.band]
axis = "y"
min = -2.0
max = -0.2
[task.scenario.nav.objective.sum.reward.cases.value.abs]
axis = "y"
scale = 2.0

[task.scenario.nav.cost.scale]
factor = -1.0
[task.scenario.nav.cost.scale.of.visited]
region = "goal"

[stop]
max_iterations = 3
"#;

    const COMPACT: &str = r#"name = "small"
seeds = [0, 1]

[task]
bound = -0.5

[task.scenario.nav]
hidden = [8]
objective = { sum = { reward = { otherwise = 0.0, cases = [
    { when = { in_region = { region = "goal" } }, value = { constant = { value = 1.0 } } },
    { when = { band = { axis = "y", min = -2.0, max = -0.2 } }, value = { abs = { axis = "y", scale = 2.0 } } },
] } } }
cost = { scale = { factor = -1.0, of = { visited = { region = "goal" } } } }

[task.scenario.nav.world]
horizon = 30
goal = { centre = [3.0, 0.0], radius = 0.5 }

[stop]
max_iterations = 3
"#;

    #[test]
    fn nested_tables_become_one_line_per_functional() {
        let table: Table = NESTED.parse().unwrap();
        let text = to_text(&table);
        assert_eq!(text, COMPACT);
        assert_eq!(text.parse::<Table>().unwrap(), table, "the text parses back to the same document");
    }

    #[test]
    fn odd_keys_are_quoted_and_empty_tables_kept() {
        let table: Table = "[a]\n\"b c\" = 1\n[d]\n".parse().unwrap();
        let text = to_text(&table);
        assert_eq!(text, "[a]\n\"b c\" = 1\n\n[d]\n");
        assert_eq!(text.parse::<Table>().unwrap(), table);
    }
}
