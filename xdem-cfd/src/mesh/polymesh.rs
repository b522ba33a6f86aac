//! Reading and writing OpenFOAM `constant/polyMesh` directories in ASCII format.
//!
//! Reads `points`, `faces`, `owner`, `neighbour` and `boundary` as written by `blockMesh`,
//! `snappyHexMesh` or `foamFormatConvert -ascii`. Patch types `patch`, `wall`, `symmetry`,
//! `symmetryPlane`, `empty`, `cyclic` (with `separationVector` or `rotationAxis`,
//! `rotationCentre`, `rotationAngle` in degrees) are understood; other types (e.g. `wedge`,
//! `processor`) are read as `patch`.
//!
//! Cyclic convention: OpenFOAM's `separationVector` and rotation map *this* patch onto its
//! `neighbourPatch`; xdem's [`CyclicTransform`] maps the partner onto this patch, so the reader
//! stores the inverse. The face-to-face match is checked when the mesh is built.

use super::{CyclicTransform, Mesh, Patch, PatchKind};
use crate::error::{CfdError, CfdResult};
use std::fmt::Write as _;
use std::path::Path;
use xdem_core::{Real, Vec3};

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Open,
    Close,
    BraceOpen,
    BraceClose,
    Semicolon,
    Word(String),
}

/// The tokens of `text` and the 1-based line each starts on (for error messages).
fn tokenize(text: &str) -> (Vec<Token>, Vec<usize>) {
    let bytes = text.as_bytes();
    let mut tokens = Vec::new();
    let mut lines = Vec::new();
    let mut line = 1;
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c.is_ascii_whitespace() {
            line += usize::from(c == b'\n');
            i += 1;
        } else if c == b'/' && bytes.get(i + 1) == Some(&b'/') {
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
        } else if c == b'/' && bytes.get(i + 1) == Some(&b'*') {
            i += 2;
            while i + 1 < bytes.len() && !(bytes[i] == b'*' && bytes[i + 1] == b'/') {
                line += usize::from(bytes[i] == b'\n');
                i += 1;
            }
            i += 2;
        } else {
            let single = match c {
                b'(' => Some(Token::Open),
                b')' => Some(Token::Close),
                b'{' => Some(Token::BraceOpen),
                b'}' => Some(Token::BraceClose),
                b';' => Some(Token::Semicolon),
                _ => None,
            };
            lines.push(line);
            if let Some(t) = single {
                tokens.push(t);
                i += 1;
            } else {
                let start = i;
                while i < bytes.len()
                    && !bytes[i].is_ascii_whitespace()
                    && !b"(){};".contains(&bytes[i])
                {
                    i += 1;
                }
                tokens.push(Token::Word(text[start..i].to_string()));
            }
        }
    }
    (tokens, lines)
}

struct Parser<'a> {
    tokens: Vec<Token>,
    lines: Vec<usize>,
    position: usize,
    path: &'a str,
}

impl<'a> Parser<'a> {
    fn new(text: &str, path: &'a str) -> Self {
        let (tokens, lines) = tokenize(text);
        let mut parser = Parser {
            tokens,
            lines,
            position: 0,
            path,
        };
        parser.skip_header();
        parser
    }

    /// A [`CfdError::MeshFile`] naming the line of the last token read (the file's last
    /// line at its end).
    fn error(&self, reason: impl Into<String>) -> CfdError {
        let line = self
            .lines
            .get(self.position.saturating_sub(1))
            .or(self.lines.last())
            .copied()
            .unwrap_or(1);
        CfdError::MeshFile {
            path: self.path.to_string(),
            reason: format!("line {line}: {}", reason.into()),
        }
    }

    fn skip_header(&mut self) {
        if self.tokens.first() == Some(&Token::Word("FoamFile".into())) {
            let mut depth = 0;
            let mut i = 1;
            while i < self.tokens.len() {
                match self.tokens[i] {
                    Token::BraceOpen => depth += 1,
                    Token::BraceClose => {
                        depth -= 1;
                        if depth == 0 {
                            i += 1;
                            break;
                        }
                    }
                    _ => {}
                }
                i += 1;
            }
            self.position = i;
        }
    }

    fn next(&mut self) -> CfdResult<Token> {
        let t = self
            .tokens
            .get(self.position)
            .cloned()
            .ok_or_else(|| self.error("unexpected end of file"))?;
        self.position += 1;
        Ok(t)
    }

    fn expect(&mut self, expected: Token) -> CfdResult<()> {
        let t = self.next()?;
        if t == expected {
            Ok(())
        } else {
            Err(self.error(format!("expected {expected:?}, found {t:?}")))
        }
    }

    fn word(&mut self) -> CfdResult<String> {
        match self.next()? {
            Token::Word(w) => Ok(w),
            t => Err(self.error(format!("expected a word or number, found {t:?}"))),
        }
    }

    fn integer(&mut self) -> CfdResult<usize> {
        let w = self.word()?;
        w.parse()
            .map_err(|_| self.error(format!("expected a non-negative integer, found `{w}`")))
    }

    fn real(&mut self) -> CfdResult<Real> {
        let w = self.word()?;
        // Rust parses `nan` and `inf`; a mesh file holds finite coordinates only.
        w.parse()
            .ok()
            .filter(|x: &Real| x.is_finite())
            .ok_or_else(|| self.error(format!("expected a finite number, found `{w}`")))
    }

    fn vector(&mut self) -> CfdResult<Vec3> {
        self.expect(Token::Open)?;
        let v = Vec3::new(self.real()?, self.real()?, self.real()?);
        self.expect(Token::Close)?;
        Ok(v)
    }

    /// `N ( item item … )`
    fn list<T>(&mut self, mut item: impl FnMut(&mut Self) -> CfdResult<T>) -> CfdResult<Vec<T>> {
        let n = self.integer()?;
        self.expect(Token::Open)?;
        // Every item takes at least one token: a corrupted count cannot reserve more than the
        // file holds.
        let mut out = Vec::with_capacity(n.min(self.tokens.len().saturating_sub(self.position)));
        for _ in 0..n {
            out.push(item(self)?);
        }
        self.expect(Token::Close)?;
        Ok(out)
    }

    /// Skips a dictionary value up to and including its `;`.
    fn skip_value(&mut self) -> CfdResult<Vec<Token>> {
        let mut value = Vec::new();
        loop {
            let t = self.next()?;
            if t == Token::Semicolon {
                return Ok(value);
            }
            value.push(t);
        }
    }
}

fn read(dir: &Path, name: &str) -> CfdResult<(String, String)> {
    let path = dir.join(name);
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| CfdError::MeshFile {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    if text.contains("format      binary") || text.contains("format binary") {
        return Err(CfdError::MeshFile {
            path: shown,
            reason: "binary format is not supported; convert with `foamFormatConvert -ascii`"
                .into(),
        });
    }
    Ok((text, shown))
}

/// Reads an OpenFOAM `polyMesh` directory (the one containing `points`, `faces`, …).
pub fn read_polymesh(dir: impl AsRef<Path>) -> CfdResult<Mesh> {
    let dir = dir.as_ref();
    let (text, path) = read(dir, "points")?;
    let points = Parser::new(&text, &path).list(|p| p.vector())?;
    let (text, path) = read(dir, "faces")?;
    let faces = Parser::new(&text, &path).list(|p| p.list(|q| q.integer()))?;
    let (text, path) = read(dir, "owner")?;
    let owner = Parser::new(&text, &path).list(|p| p.integer())?;
    let (text, path) = read(dir, "neighbour")?;
    let neighbour = Parser::new(&text, &path).list(|p| p.integer())?;
    let (text, path) = read(dir, "boundary")?;
    let mut parser = Parser::new(&text, &path);
    let entries = parser.list(|p| {
        let name = p.word()?;
        p.expect(Token::BraceOpen)?;
        let mut dict: Vec<(String, Vec<Token>)> = Vec::new();
        loop {
            match p.next()? {
                Token::BraceClose => break,
                Token::Word(key) => {
                    let value = p.skip_value()?;
                    dict.push((key, value));
                }
                t => return Err(p.error(format!("unexpected {t:?} in patch `{name}`"))),
            }
        }
        Ok((name, dict))
    })?;
    let mut patches = Vec::with_capacity(entries.len());
    for (name, dict) in entries {
        let get = |key: &str| dict.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
        let word_of = |key: &str| -> Option<String> {
            get(key).and_then(|v| match v.first() {
                Some(Token::Word(w)) => Some(w.clone()),
                _ => None,
            })
        };
        let number_of = |key: &str| -> CfdResult<Real> {
            word_of(key)
                .and_then(|w| w.parse().ok())
                .filter(|x: &Real| x.is_finite())
                .ok_or_else(|| CfdError::MeshFile {
                    path: path.clone(),
                    reason: format!("patch `{name}`: missing or invalid `{key}`"),
                })
        };
        let vector_of = |key: &str| -> CfdResult<Vec3> {
            let v = get(key).unwrap_or_default();
            let numbers: Vec<Real> = v
                .iter()
                .filter_map(|t| match t {
                    Token::Word(w) => w.parse().ok(),
                    _ => None,
                })
                .filter(|x: &Real| x.is_finite())
                .collect();
            if numbers.len() == 3 {
                Ok(Vec3::new(numbers[0], numbers[1], numbers[2]))
            } else {
                Err(CfdError::MeshFile {
                    path: path.clone(),
                    reason: format!("patch `{name}`: missing or invalid vector `{key}`"),
                })
            }
        };
        // Face counts and offsets are whole numbers: parsed as such, so that `-1` or `2.5` is
        // named instead of saturating to another number.
        let count_of = |key: &str| -> CfdResult<usize> {
            let word = word_of(key).ok_or_else(|| CfdError::MeshFile {
                path: path.clone(),
                reason: format!("patch `{name}`: missing `{key}`"),
            })?;
            word.parse().map_err(|_| CfdError::MeshFile {
                path: path.clone(),
                reason: format!("patch `{name}`: `{key}` is `{word}`, not a whole number >= 0"),
            })
        };
        let size = count_of("nFaces")?;
        let start = count_of("startFace")?;
        let kind = match word_of("type").as_deref() {
            Some("wall") => PatchKind::Wall,
            Some("symmetry") | Some("symmetryPlane") => PatchKind::Symmetry,
            Some("empty") => PatchKind::Empty,
            Some("cyclic") => {
                let neighbour_patch =
                    word_of("neighbourPatch").ok_or_else(|| CfdError::MeshFile {
                        path: path.clone(),
                        reason: format!("cyclic patch `{name}` has no `neighbourPatch`"),
                    })?;
                let forward = if get("rotationAxis").is_some() {
                    CyclicTransform::Rotation {
                        origin: vector_of("rotationCentre").unwrap_or_else(|_| Vec3::zeros()),
                        axis: vector_of("rotationAxis")?,
                        angle: number_of("rotationAngle")?.to_radians(),
                    }
                } else {
                    CyclicTransform::Translation(
                        vector_of("separationVector").unwrap_or_else(|_| Vec3::zeros()),
                    )
                };
                PatchKind::Cyclic {
                    neighbour_patch,
                    transform: forward.inverse(),
                }
            }
            _ => PatchKind::Patch,
        };
        patches.push(Patch {
            name,
            kind,
            start,
            size,
        });
    }
    match Mesh::new(
        points.clone(),
        faces.clone(),
        owner.clone(),
        neighbour.clone(),
        patches.clone(),
    ) {
        // Writers differ on the direction of the cyclic transform; the geometric face match
        // decides, so a mesh is accepted only if one of the two directions fits exactly.
        Err(CfdError::InvalidCyclic { .. }) => {
            let flipped = patches
                .into_iter()
                .map(|mut p| {
                    if let PatchKind::Cyclic { transform, .. } = &mut p.kind {
                        *transform = transform.inverse();
                    }
                    p
                })
                .collect();
            Mesh::new(points, faces, owner, neighbour, flipped)
        }
        other => other,
    }
}

fn header(class: &str, object: &str) -> String {
    header_at(class, object, "constant/polyMesh")
}

fn header_at(class: &str, object: &str, location: &str) -> String {
    format!(
        "FoamFile\n{{\n    version     2.0;\n    format      ascii;\n    class       {class};\n    \
         location    \"{location}\";\n    object      {object};\n}}\n\n"
    )
}

/// Reads an ASCII OpenFOAM `labelList` file at `path`: `owner`, `cellProcAddressing`,
/// `constant/cellDecomposition` (the file of `decomposePar`'s `manual` method), …
///
/// # Errors
/// [`CfdError::MeshFile`] naming the file (and line) for a missing, binary or malformed file.
pub fn read_label_list(path: impl AsRef<Path>) -> CfdResult<Vec<usize>> {
    let path = path.as_ref();
    let (text, shown) = read(Path::new(""), &path.to_string_lossy())?;
    Parser::new(&text, &shown).list(|p| p.integer())
}

/// Reads an ASCII OpenFOAM `labelList` file of signed labels at `path`, such as
/// `faceProcAddressing` (`±(face + 1)`, negative for a face reversed on the processor).
///
/// # Errors
/// [`CfdError::MeshFile`] naming the file (and line) for a missing, binary or malformed file.
pub fn read_signed_label_list(path: impl AsRef<Path>) -> CfdResult<Vec<i64>> {
    let path = path.as_ref();
    let (text, shown) = read(Path::new(""), &path.to_string_lossy())?;
    Parser::new(&text, &shown).list(|p| {
        let w = p.word()?;
        w.parse()
            .map_err(|_| p.error(format!("expected an integer, found `{w}`")))
    })
}

/// Writes `labels` as an ASCII OpenFOAM `labelList` file at `path` (object named after the
/// file, header `location` e.g. `"constant"`), one label per line.
///
/// # Errors
/// [`CfdError::Output`] naming the file if it cannot be written.
pub fn write_label_list(path: impl AsRef<Path>, location: &str, labels: &[usize]) -> CfdResult<()> {
    let path = path.as_ref();
    let object = path
        .file_name()
        .map_or_else(|| "labels".into(), |n| n.to_string_lossy().into_owned());
    let mut s = header_at("labelList", &object, location);
    let _ = writeln!(s, "{}\n(", labels.len());
    for label in labels {
        let _ = writeln!(s, "{label}");
    }
    s.push_str(")\n");
    std::fs::write(path, s).map_err(|e| CfdError::Output {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// Writes `mesh` as an ASCII OpenFOAM `polyMesh` directory (created if missing).
pub fn write_polymesh(mesh: &Mesh, dir: impl AsRef<Path>) -> CfdResult<()> {
    let dir = dir.as_ref();
    let io = |e: std::io::Error| CfdError::Output {
        path: dir.display().to_string(),
        reason: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let mut s = header("vectorField", "points");
    let _ = writeln!(s, "{}\n(", mesh.points().len());
    for p in mesh.points() {
        let _ = writeln!(s, "({:.17e} {:.17e} {:.17e})", p.x, p.y, p.z);
    }
    s.push_str(")\n");
    std::fs::write(dir.join("points"), s).map_err(io)?;
    let mut s = header("faceList", "faces");
    let _ = writeln!(s, "{}\n(", mesh.n_faces());
    for face in mesh.faces() {
        let items: Vec<String> = face.iter().map(|p| p.to_string()).collect();
        let _ = writeln!(s, "{}({})", face.len(), items.join(" "));
    }
    s.push_str(")\n");
    std::fs::write(dir.join("faces"), s).map_err(io)?;
    for (name, list) in [("owner", mesh.owner()), ("neighbour", mesh.neighbour())] {
        let mut s = header("labelList", name);
        let _ = writeln!(s, "{}\n(", list.len());
        for c in list {
            let _ = writeln!(s, "{c}");
        }
        s.push_str(")\n");
        std::fs::write(dir.join(name), s).map_err(io)?;
    }
    let mut s = header("polyBoundaryMesh", "boundary");
    let _ = writeln!(s, "{}\n(", mesh.patches().len());
    for patch in mesh.patches() {
        let _ = writeln!(
            s,
            "    {}\n    {{\n        type            {};",
            patch.name,
            patch.kind.keyword()
        );
        if let PatchKind::Cyclic {
            neighbour_patch,
            transform,
        } = &patch.kind
        {
            let _ = writeln!(s, "        neighbourPatch  {neighbour_patch};");
            match transform.inverse() {
                CyclicTransform::Translation(v) => {
                    let _ = writeln!(s, "        transform       translational;");
                    let _ = writeln!(
                        s,
                        "        separationVector ({:.17e} {:.17e} {:.17e});",
                        v.x, v.y, v.z
                    );
                }
                CyclicTransform::Rotation {
                    origin,
                    axis,
                    angle,
                } => {
                    let _ = writeln!(s, "        transform       rotational;");
                    let _ = writeln!(
                        s,
                        "        rotationAxis    ({:.17e} {:.17e} {:.17e});",
                        axis.x, axis.y, axis.z
                    );
                    let _ = writeln!(
                        s,
                        "        rotationCentre  ({:.17e} {:.17e} {:.17e});",
                        origin.x, origin.y, origin.z
                    );
                    let _ = writeln!(s, "        rotationAngle   {:.17e};", angle.to_degrees());
                }
            }
        }
        let _ = writeln!(
            s,
            "        nFaces          {};\n        startFace       {};\n    }}",
            patch.size, patch.start
        );
    }
    s.push_str(")\n");
    std::fs::write(dir.join("boundary"), s).map_err(io)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokenizer_skips_comments() {
        let (t, lines) = tokenize("/* a\n */ 2 // b\n( 1 2 )");
        assert_eq!(t.len(), 5);
        assert_eq!(lines, [2, 3, 3, 3, 3]);
    }
}
