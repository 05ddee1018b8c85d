//! Render farms: an image split into row tiles (`render --tile I/N`), each written as an
//! OpenEXR file holding only its rows (its data window) and, in its header, what it belongs
//! to; `radioray merge` puts the tiles back together and refuses tiles that do not belong
//! together or a set with tiles missing. Every pixel has its own seeds, so a tile's pixels
//! are the same bits as in a single render of the whole image.

use std::collections::BTreeMap;
use std::path::Path;

use exr::meta::attribute::{AttributeValue, Text};
use exr::prelude::*;

use crate::error::{Error, Result};

/// Rows `y0..y1` of tile `index` of `count` over `height` rows: equal bands, the extra rows
/// spread one each over the later tiles.
pub fn tile_rows(index: u32, count: u32, height: u32) -> (u32, u32) {
    let at = |i: u32| (i as u64 * height as u64 / count as u64) as u32;
    (at(index), at(index + 1))
}

/// `I/N` of `--tile`: tile I (0-based, as a Slurm array's task id) of N.
pub fn parse_tile(text: &str, height: u32) -> Result<(u32, u32)> {
    let bad = |why: &str| Error::Input(format!("--tile {text}: {why}; give I/N, tile I (0 to N − 1) of N"));
    let (i, n) = text.split_once('/').ok_or_else(|| bad("no '/'"))?;
    let i: u32 = i.trim().parse().map_err(|_| bad("I is not a whole number"))?;
    let n: u32 = n.trim().parse().map_err(|_| bad("N is not a whole number"))?;
    if n == 0 || i >= n {
        return Err(bad(&format!("I = {i} is not below N = {n}")));
    }
    if n > height {
        return Err(bad(&format!("{n} tiles of an image {height} rows high would leave tiles without rows")));
    }
    Ok((i, n))
}

/// What a tile belongs to, written into its header. Tiles merge only if all of it but the
/// index agrees.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TileMeta {
    pub index: u32,
    pub count: u32,
    /// Hex hashes: the scene (geometry, materials, lights), the render settings and view
    /// (followed by `/` and the traversal that traced the tile, `bvh` or `rayquery`), and
    /// the pass-1 result's cache key.
    pub scene: String,
    pub settings: String,
    pub pass1: String,
    pub view: String,
    pub version: String,
    pub width: u32,
    pub height: u32,
}

const PREFIX: &str = "radioray.";

impl TileMeta {
    fn attributes(&self) -> Vec<(String, String)> {
        vec![
            ("tile".into(), format!("{}/{}", self.index, self.count)),
            ("scene".into(), self.scene.clone()),
            ("settings".into(), self.settings.clone()),
            ("pass1".into(), self.pass1.clone()),
            ("view".into(), self.view.clone()),
            ("version".into(), self.version.clone()),
        ]
    }

    /// What must agree between tiles of one image, by name.
    fn identity(&self) -> Vec<(&'static str, String)> {
        vec![
            ("tile count", self.count.to_string()),
            ("scene", self.scene.clone()),
            ("render settings", self.settings.clone()),
            ("pass-1 result", self.pass1.clone()),
            ("view", self.view.clone()),
            ("radioray version", self.version.clone()),
            ("image size", format!("{}x{}", self.width, self.height)),
        ]
    }
}

/// Writes rows `y0 .. y0 + rows` of a `meta.width × meta.height` image as an EXR whose data
/// window is those rows, with `meta` in the header.
pub fn write_tile(path: &Path, meta: &TileMeta, y0: u32, pixels: &[[f32; 3]]) -> Result<()> {
    let width = meta.width as usize;
    let rows = pixels.len() / width.max(1);
    let attributes = meta.attributes().into_iter().map(|(k, v)| (format!("{PREFIX}{k}"), v)).collect();
    crate::image_io::write_exr_window(
        path,
        width,
        rows,
        (0, y0 as i32),
        Some((meta.width as usize, meta.height as usize)),
        pixels,
        attributes,
    )
}

/// A tile read back: its header and rows.
pub struct Tile {
    pub meta: TileMeta,
    pub y0: u32,
    pub rows: u32,
    pub pixels: Vec<[f32; 3]>,
}

pub fn read_tile(path: &Path) -> Result<Tile> {
    let shown = path.display().to_string();
    // The layer's storage: its width, to place each pixel the crate hands over by position.
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size, _| (size.width(), vec![[0f32; 3]; size.width() * size.height()]),
            |(w, v): &mut (usize, Vec<[f32; 3]>), p: Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                v[p.y() * *w + p.x()] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| Error::Input(format!("{shown}: cannot read the tile: {e}")))?;
    let layer = &image.layer_data;
    let text = |key: &str| -> Result<String> {
        let name = Text::from(format!("{PREFIX}{key}").as_str());
        match layer.attributes.other.get(&name).or_else(|| image.attributes.other.get(&name)) {
            Some(AttributeValue::Text(t)) => Ok(t.to_string()),
            _ => Err(Error::Input(format!("{shown}: not a radioray tile: its header has no '{PREFIX}{key}'"))),
        }
    };
    let tile = text("tile")?;
    let (index, count) = tile
        .split_once('/')
        .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
        .ok_or_else(|| Error::Input(format!("{shown}: its tile attribute '{tile}' is not I/N")))?;
    let display = image.attributes.display_window.size;
    let meta = TileMeta {
        index,
        count,
        scene: text("scene")?,
        settings: text("settings")?,
        pass1: text("pass1")?,
        view: text("view")?,
        version: text("version")?,
        width: display.width() as u32,
        height: display.height() as u32,
    };
    let (w, pixels) = layer.channel_data.pixels.clone();
    let y0 = layer.attributes.layer_position.y().max(0) as u32;
    let rows = (pixels.len() / w.max(1)) as u32;
    if w as u32 != meta.width || layer.attributes.layer_position.x() != 0 {
        return Err(Error::Input(format!(
            "{shown}: the tile is {w} pixels wide at x = {}, not the image's full width {}",
            layer.attributes.layer_position.x(),
            meta.width
        )));
    }
    Ok(Tile { meta, y0, rows, pixels })
}

/// Puts tiles back together: every tile of one image (same scene, settings, pass-1 result,
/// view, version, size and count), each index once, each with the rows `tile_rows` gives
/// it. Returns (width, height, pixels, the first tile's header).
pub fn merge(paths: &[std::path::PathBuf]) -> Result<(u32, u32, Vec<[f32; 3]>, TileMeta)> {
    if paths.is_empty() {
        return Err(Error::Input("merge: give the tiles to merge".into()));
    }
    let mut tiles: BTreeMap<u32, (String, Tile)> = BTreeMap::new();
    let mut first: Option<(String, TileMeta)> = None;
    for path in paths {
        let shown = path.display().to_string();
        let tile = read_tile(path)?;
        if let Some((first_path, m)) = &first {
            for ((what, a), (_, b)) in m.identity().into_iter().zip(tile.meta.identity()) {
                if a != b {
                    return Err(Error::Input(format!(
                        "{shown}: does not belong with {first_path}: another {what} ({b} against {a}); \
                         merge only the tiles of one render"
                    )));
                }
            }
        } else {
            first = Some((shown.clone(), tile.meta.clone()));
        }
        let (y0, y1) = tile_rows(tile.meta.index, tile.meta.count, tile.meta.height);
        if tile.y0 != y0 || tile.rows != y1 - y0 {
            return Err(Error::Input(format!(
                "{shown}: tile {}/{} holds rows {}..{}, it should hold {y0}..{y1}",
                tile.meta.index,
                tile.meta.count,
                tile.y0,
                tile.y0 + tile.rows
            )));
        }
        if let Some((other, _)) = tiles.get(&tile.meta.index) {
            return Err(Error::Input(format!(
                "{shown}: tile {} is also {other}; give each tile once",
                tile.meta.index
            )));
        }
        tiles.insert(tile.meta.index, (shown, tile));
    }
    let (_, meta) = first.expect("at least one tile");
    let missing: Vec<String> = (0..meta.count).filter(|i| !tiles.contains_key(i)).map(|i| i.to_string()).collect();
    if !missing.is_empty() {
        return Err(Error::Input(format!(
            "merge: {} of {} tiles missing: {} (render them with --tile I/{})",
            missing.len(),
            meta.count,
            missing.join(", "),
            meta.count
        )));
    }
    let mut pixels = vec![[0f32; 3]; meta.width as usize * meta.height as usize];
    for (_, tile) in tiles.values() {
        let start = tile.y0 as usize * meta.width as usize;
        pixels[start..start + tile.pixels.len()].copy_from_slice(&tile.pixels);
    }
    Ok((meta.width, meta.height, pixels, meta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_split_the_rows_once() {
        for (n, h) in [(1, 7), (4, 48), (3, 10), (7, 7), (5, 1080)] {
            let mut next = 0;
            for i in 0..n {
                let (a, b) = tile_rows(i, n, h);
                assert_eq!(a, next, "{i}/{n} of {h}");
                assert!(b > a, "{i}/{n} of {h} is empty");
                next = b;
            }
            assert_eq!(next, h);
        }
    }

    #[test]
    fn bad_tile_options() {
        for (text, why) in [
            ("3", "no '/'"),
            ("4/4", "not below"),
            ("a/4", "not a whole"),
            ("0/0", "not below"),
            ("0/50", "without rows"),
        ] {
            let e = parse_tile(text, 48).expect_err(text).to_string();
            assert!(e.contains(why) && e.contains(text), "{text}: {e}");
        }
        assert_eq!(parse_tile("3/8", 48).unwrap(), (3, 8));
    }
}
