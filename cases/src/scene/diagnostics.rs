//! Diagnostics of a scene file: one [`SceneIssue`] per problem naming the field and the fix,
//! the nearest valid key for a misspelt one, and parse errors told by line and table.

/// One problem found in a scene: the dotted field name and what is allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneIssue {
    /// Dotted path of the field, e.g. `solid.shear_modulus`.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl std::fmt::Display for SceneIssue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Messages that read as a predicate of the field follow it directly.
        let predicate = [
            "is ",
            "= ",
            "and ",
            "places ",
            "lists ",
            "contains ",
            "must ",
            "needs ",
            "an inflow",
        ]
        .iter()
        .any(|p| self.message.starts_with(p));
        if predicate {
            write!(f, "`{}` {}", self.field, self.message)
        } else {
            write!(f, "`{}`: {}", self.field, self.message)
        }
    }
}

/// Levenshtein edit distance between two strings.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for i in 1..=a.len() {
        cur[0] = i;
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            cur[j] = (prev[j] + 1).min(cur[j - 1] + 1).min(prev[j - 1] + cost);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidate nearest to `word` by edit distance (ties: first listed).
pub fn nearest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    candidates
        .iter()
        .min_by_key(|c| edit_distance(word, c))
        .copied()
}

/// Backticked tokens of a serde message, in order.
fn backticked(message: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = message;
    while let Some(start) = rest.find('`') {
        let after = &rest[start + 1..];
        match after.find('`') {
            Some(end) => {
                out.push(after[..end].to_string());
                rest = &after[end + 1..];
            }
            None => break,
        }
    }
    out
}

/// Name of the `[table]` (or `[[array]]`) header in force at byte `offset` of `text`.
fn table_at(text: &str, offset: usize) -> Option<String> {
    let mut table = None;
    let mut pos = 0;
    for line in text.split_inclusive('\n') {
        if pos > offset {
            break;
        }
        let t = line.trim();
        if t.starts_with('[') {
            if let Some(end) = t.find(']') {
                table = Some(
                    t[1..end]
                        .trim_matches(|c| c == '[' || c == ']')
                        .trim()
                        .to_string(),
                );
            }
        }
        pos += line.len();
    }
    table
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Translates a TOML/serde error into one line naming the field and what is allowed.
pub(crate) fn describe_parse_error(text: &str, err: &toml::de::Error) -> String {
    let msg = err.message().trim().to_string();
    let offset = err.span().map(|s| s.start).unwrap_or(0);
    let line = line_of(text, offset);
    let table = table_at(text, offset);
    let qualify = |key: &str| match &table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    };
    let ticks = backticked(&msg);
    if msg.starts_with("unknown field") && !ticks.is_empty() {
        let unknown = &ticks[0];
        let allowed: Vec<&str> = ticks[1..].iter().map(|s| s.as_str()).collect();
        let hint = match nearest(unknown, &allowed) {
            Some(n) => format!("did you mean `{}`? ", qualify(n)),
            None => String::new(),
        };
        return format!(
            "line {line}: unknown key `{}`; {hint}allowed keys here: {}",
            qualify(unknown),
            allowed.join(", ")
        );
    }
    if msg.starts_with("unknown variant") && !ticks.is_empty() {
        let unknown = &ticks[0];
        let allowed: Vec<&str> = ticks[1..].iter().map(|s| s.as_str()).collect();
        let key = key_at(text, offset)
            .map(|k| qualify(&k))
            .unwrap_or_else(|| "value".into());
        let hint = match nearest(unknown, &allowed) {
            Some(n) => format!("did you mean \"{n}\"? "),
            None => String::new(),
        };
        return format!(
            "line {line}: `{key}` = \"{unknown}\" is not a known value; {hint}allowed: {}",
            allowed.join(", ")
        );
    }
    if msg.starts_with("missing field") && !ticks.is_empty() {
        let field = &ticks[0];
        // A missing top-level section is reported at the document start.
        let path = if err.span().map(|s| s.start == 0).unwrap_or(true)
            && ["channel", "particle", "fluid", "solid", "time", "effects"]
                .contains(&field.as_str())
        {
            field.to_string()
        } else {
            qualify(field)
        };
        return format!(
            "line {line}: `{path}` is missing; it is required (see `ekfsi scene --template`)"
        );
    }
    let key = key_at(text, offset).map(|k| qualify(&k));
    match key {
        Some(k) => format!("line {line}: `{k}`: {msg}"),
        None => format!("line {line}: {msg}"),
    }
}

/// The key assigned on the line containing `offset`, if that line is `key = value`.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let start = text[..offset.min(text.len())]
        .rfind('\n')
        .map(|i| i + 1)
        .unwrap_or(0);
    let line = text[start..].lines().next()?;
    let eq = line.find('=')?;
    let key = line[..eq].trim();
    if key.is_empty() || key.starts_with('#') || key.starts_with('[') {
        None
    } else {
        Some(key.to_string())
    }
}
