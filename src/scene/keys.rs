//! Key checking for the native format, run on the raw TOML table before the typed
//! serde pass. serde's `deny_unknown_fields` (kept in `native.rs` as a backstop) says
//! "unknown field `radus`" with a line number, but cannot name the object nor suggest
//! the key the user meant; this pass can, because it knows which section it is in.
//! It only looks at key names: types and values are left to serde and `validate`.

use crate::error::{Error, Result};
use toml::{Table, Value};

/// The keys one kind of table takes. The lists must match the serde structs in
/// `native.rs`; the docs example (which uses every key) is parsed by a test to keep
/// both honest.
pub struct Keys {
    /// What the table is, for messages: "a sphere", "the camera".
    pub what: &'static str,
    pub required: &'static [&'static str],
    pub optional: &'static [&'static str],
}

pub const TOP: Keys = Keys {
    what: "a scene file",
    required: &["camera"],
    optional: &["cameras", "render", "materials", "objects", "point_lights"],
};
/// Top-level keys outside `TOP`, because the README's example (which must use every key
/// of `TOP`, see the test below) is parsed on its own and cannot include a file.
pub const TOP_EXTRA_OPTIONAL: &[&str] = &["include"];
/// An `[[include]]` entry (src/scene/include.rs); the README's glTF section shows one.
pub const INCLUDE: Keys =
    Keys { what: "an include", required: &["file"], optional: &["translate", "rotate_y_deg", "scale"] };
pub const CAMERA: Keys =
    Keys { what: "[camera]", required: &["eye", "target", "up", "fov_y_deg", "width", "height"], optional: &[] };
/// A `[[cameras]]` entry: a named view, the keys of `[camera]` and its name.
pub const NAMED_CAMERA: Keys = Keys {
    what: "a [[cameras]] view",
    required: &["name", "eye", "target", "up", "fov_y_deg", "width", "height"],
    optional: &[],
};
pub const RENDER: Keys = Keys {
    what: "[render]",
    required: &[],
    optional: &["spp", "max_depth", "seed", "form_factor", "shadow_rays", "exposure"],
};
pub const MATERIAL: Keys =
    Keys { what: "a material", required: &[], optional: &["diffuse", "emission", "mirror", "transmission", "ior"] };
pub const POINT_LIGHT: Keys = Keys { what: "a point light", required: &["position", "intensity"], optional: &["name"] };

/// Keys every object takes, whatever its type.
pub const OBJECT_COMMON_REQUIRED: &[&str] = &["type", "material"];
pub const OBJECT_COMMON_OPTIONAL: &[&str] = &["name", "source"];

/// `(type, keys of that type beyond the common ones)`.
pub const OBJECT_TYPES: &[(&str, Keys)] = &[
    ("quad", Keys { what: "a quad", required: &["origin", "edge_u", "edge_v"], optional: &[] }),
    ("polygon", Keys { what: "a polygon", required: &["vertices"], optional: &[] }),
    ("mesh", Keys { what: "a mesh", required: &["vertices", "triangles"], optional: &[] }),
    ("sphere", Keys { what: "a sphere", required: &["center", "radius"], optional: &["clip_normal", "clip_offset"] }),
    ("cylinder", Keys { what: "a cylinder", required: &["base", "top", "radius"], optional: &["caps"] }),
    ("box", Keys { what: "a box", required: &["min", "max"], optional: &["rotate_y_deg"] }),
];

/// Checks `table` against `keys`: every key known, every required key present.
/// `fail` turns a message into the error (it knows the file and the object).
pub fn check(table: &Table, keys: &Keys, fail: &dyn Fn(String) -> Error) -> Result<()> {
    let extra: &[&str] = &[];
    check_with(table, keys, extra, extra, fail)
}

/// `check` with extra required / optional keys (the common keys of an object).
pub fn check_with(
    table: &Table,
    keys: &Keys,
    more_required: &[&str],
    more_optional: &[&str],
    fail: &dyn Fn(String) -> Error,
) -> Result<()> {
    let required: Vec<&str> = more_required.iter().chain(keys.required).copied().collect();
    let known: Vec<&str> = required.iter().copied().chain(more_optional.iter().chain(keys.optional).copied()).collect();
    for key in table.keys() {
        if !known.contains(&key.as_str()) {
            return Err(fail(format!(
                "unknown key '{key}'{}; the keys of {} are {}",
                did_you_mean(key, &known),
                keys.what,
                known.join(", ")
            )));
        }
    }
    if let Some(missing) = required.iter().find(|k| !table.contains_key(**k)) {
        return Err(fail(format!("missing key '{missing}'; {} needs {}", keys.what, required.join(", "))));
    }
    Ok(())
}

/// The keys of an object of type `name`, or an error with a suggestion.
pub fn object_type(value: Option<&Value>) -> std::result::Result<&'static Keys, String> {
    let names: Vec<&str> = OBJECT_TYPES.iter().map(|(n, _)| *n).collect();
    let Some(value) = value else {
        return Err(format!("missing key 'type' (one of {})", names.join(", ")));
    };
    let Some(name) = value.as_str() else {
        return Err(format!("'type' must be a string, one of {}", names.join(", ")));
    };
    match OBJECT_TYPES.iter().find(|(n, _)| *n == name) {
        Some((_, keys)) => Ok(keys),
        None => Err(format!("unknown type '{name}'{}; the types are {}", did_you_mean(name, &names), names.join(", "))),
    }
}

/// ` (did you mean 'radius'?)` when one candidate is a small edit away, else "".
pub fn did_you_mean(word: &str, candidates: &[&str]) -> String {
    // One edit per three characters (at least one): close enough to be a typo,
    // far enough that "up" does not suggest "eye".
    let budget = (word.chars().count() / 3).clamp(1, 3);
    candidates
        .iter()
        .map(|c| (edit_distance(&word.to_lowercase(), &c.to_lowercase()), *c))
        .filter(|(d, _)| *d <= budget)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| format!(" (did you mean '{c}'?)"))
        .unwrap_or_default()
}

/// Optimal string alignment distance: insertions, deletions, substitutions and
/// transpositions of neighbours ("raduis" is one edit from "radius") each cost 1.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    // d[i][j] = distance between a[..i] and b[..j].
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    d[0] = (0..=b.len()).collect();
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            d[i][j] = (d[i - 1][j] + 1).min(d[i][j - 1] + 1).min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d[i][j] = d[i][j].min(d[i - 2][j - 2] + 1);
            }
        }
    }
    d[a.len()][b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        assert_eq!(edit_distance("radius", "radius"), 0);
        assert_eq!(edit_distance("radus", "radius"), 1);
        assert_eq!(edit_distance("raduis", "radius"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    /// The docs example uses every key; these lists must be exactly the keys it uses
    /// (the integration test checks serde accepts them all).
    #[test]
    fn lists_match_the_docs_example() {
        let doc = include_str!("../../README.md");
        let start = doc.find("```toml\n").expect("a toml block") + "```toml\n".len();
        let end = start + doc[start..].find("```").expect("the block ends");
        let top: Table = doc[start..end].parse().expect("the example is TOML");
        let sorted = |keys: Vec<&str>| {
            let mut k: Vec<String> = keys.into_iter().map(String::from).collect();
            k.sort();
            k
        };
        let used = |t: &Table| sorted(t.keys().map(String::as_str).collect());
        let all = |k: &Keys| sorted(k.required.iter().chain(k.optional).copied().collect());
        let section = |name: &str| top[name].as_table().expect("a table").clone();
        assert_eq!(used(&top), all(&TOP));
        assert_eq!(used(&section("camera")), all(&CAMERA));
        assert_eq!(used(top["cameras"][0].as_table().expect("a [[cameras]] entry")), all(&NAMED_CAMERA));
        assert_eq!(used(&section("render")), all(&RENDER));
        let mut material_keys: Vec<&str> = Vec::new();
        let materials = section("materials");
        for m in materials.values() {
            material_keys.extend(m.as_table().expect("a table").keys().map(String::as_str));
        }
        material_keys.sort();
        material_keys.dedup();
        assert_eq!(sorted(material_keys), all(&MATERIAL));
        for (kind, keys) in OBJECT_TYPES {
            let mut expected = all(keys);
            expected.extend(OBJECT_COMMON_REQUIRED.iter().map(|k| k.to_string()));
            let objects = top["objects"].as_array().expect("objects");
            let mut of_kind = objects.iter().filter_map(Value::as_table).filter(|t| t["type"].as_str() == Some(kind));
            let object = of_kind.next().unwrap_or_else(|| panic!("the docs example has no {kind}"));
            let mut got = used(object);
            got.retain(|k| !OBJECT_COMMON_OPTIONAL.contains(&k.as_str()));
            expected.sort();
            assert_eq!(got, expected, "{kind}");
        }
        for key in OBJECT_COMMON_OPTIONAL {
            let objects = top["objects"].as_array().expect("objects");
            assert!(objects.iter().any(|o| o.get(key).is_some()), "no object uses '{key}'");
        }
        let light = top["point_lights"][0].as_table().expect("a point light");
        assert_eq!(used(light), all(&POINT_LIGHT));
    }

    #[test]
    fn suggestions() {
        let keys = ["center", "radius", "name"];
        assert_eq!(did_you_mean("radus", &keys), " (did you mean 'radius'?)");
        assert_eq!(did_you_mean("Center", &keys), " (did you mean 'center'?)");
        assert_eq!(did_you_mean("colour", &keys), "");
        assert_eq!(did_you_mean("up", &["eye"]), "");
    }
}
