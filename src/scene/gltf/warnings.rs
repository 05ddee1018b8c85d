//! Importer warnings, each listed once: every approximation the importer makes is
//! recorded under one key with the items (materials, primitives, lights) it applies to,
//! and `finish` turns each key into one line, so a file with 300 glossy materials gives
//! one warning, not 300.

use std::collections::HashSet;

/// What one warning says: `what` names the kind of item ("materials with ..."), `then`
/// what the importer did about it.
pub struct Kind {
    pub what: &'static str,
    pub then: &'static str,
}

#[derive(Default)]
pub struct Warnings {
    /// In the order first seen, so the output does not depend on hashing.
    entries: Vec<(&'static Kind, Vec<String>)>,
    /// (kind's address, item) pairs already recorded: a file with 10⁵ primitives must not
    /// make `add` quadratic.
    seen: HashSet<(usize, String)>,
}

/// Items named in a warning line; the rest are counted.
const NAMED: usize = 4;

impl Warnings {
    /// Records that `item` is approximated as `kind` says; an item is listed once per kind.
    pub fn add(&mut self, kind: &'static Kind, item: impl Into<String>) {
        let item = item.into();
        if !self.seen.insert((kind as *const Kind as usize, item.clone())) {
            return;
        }
        let i = match self.entries.iter().position(|(k, _)| std::ptr::eq(*k, kind)) {
            Some(i) => i,
            None => {
                self.entries.push((kind, Vec::new()));
                self.entries.len() - 1
            }
        };
        self.entries[i].1.push(item);
    }

    /// Adds `other`'s entries (kinds already here get its items).
    pub fn extend(&mut self, other: Warnings) {
        for (kind, items) in other.entries {
            if items.is_empty() {
                self.note(kind);
            }
            for item in items {
                self.add(kind, item);
            }
        }
    }

    /// Records a fact about the whole file (no items): `file: {what}: {then}`.
    pub fn note(&mut self, kind: &'static Kind) {
        if !self.entries.iter().any(|(k, _)| std::ptr::eq(*k, kind)) {
            self.entries.push((kind, Vec::new()));
        }
    }

    /// One line per kind: `file: materials with ... (3: 'a', 'b', 'c'): rendered as ...`.
    pub fn finish(self, file: &str) -> Vec<String> {
        self.entries
            .into_iter()
            .map(|(kind, items)| {
                if items.is_empty() {
                    return format!("{file}: {}: {}", kind.what, kind.then);
                }
                let mut names: Vec<String> = items.iter().take(NAMED).map(|i| format!("'{i}'")).collect();
                if items.len() > NAMED {
                    names.push(format!("and {} more", items.len() - NAMED));
                }
                format!("{file}: {} ({}: {}): {}", kind.what, items.len(), names.join(", "), kind.then)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    static GLOSSY: Kind = Kind { what: "glossy things", then: "made matte" };
    static OTHER: Kind = Kind { what: "other things", then: "ignored" };
    static NOTE: Kind = Kind { what: "no camera", then: "framed" };

    #[test]
    fn each_kind_once_items_once() {
        let mut w = Warnings::default();
        for name in ["a", "b", "a", "c", "d", "e", "f"] {
            w.add(&GLOSSY, name);
        }
        w.add(&OTHER, "x");
        w.note(&NOTE);
        w.note(&NOTE);
        let lines = w.finish("f.gltf");
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[2], "f.gltf: no camera: framed");
        assert_eq!(lines[0], "f.gltf: glossy things (6: 'a', 'b', 'c', 'd', and 2 more): made matte");
        assert_eq!(lines[1], "f.gltf: other things (1: 'x'): ignored");
    }
}
