//! The pbrt-v3 scene language: a tokenizer and a parser that reports each directive, with
//! its location, to a [`ParserTarget`]. Building objects is the target's business.

use super::error::{read_source, Loc, SceneError, SourceFile};
use super::params::{Param, ParamSet, ParamType, ParamValue};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Str(String),
    Num(f64),
    Ident(String),
    LBracket,
    RBracket,
}

#[derive(Clone, Debug)]
struct Token {
    tok: Tok,
    line: u32,
    col: u32,
    /// index into [`Stream::files`]
    file: u32,
}

struct Tokenizer {
    file: Arc<SourceFile>,
    file_index: u32,
    pos: usize,
    line: u32,
    col: u32,
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Str(s) => format!("the string \"{s}\""),
        Tok::Num(n) => format!("the number {n}"),
        Tok::Ident(s) => format!("'{s}'"),
        Tok::LBracket => "'['".into(),
        Tok::RBracket => "']'".into(),
    }
}

impl Tokenizer {
    fn new(file: Arc<SourceFile>, file_index: u32) -> Tokenizer {
        Tokenizer {
            file,
            file_index,
            pos: 0,
            line: 1,
            col: 1,
        }
    }

    fn loc(&self, line: u32, col: u32) -> Loc {
        Loc {
            file: self.file.clone(),
            line,
            col,
        }
    }

    fn here(&self) -> Loc {
        self.loc(self.line, self.col)
    }

    fn bump(&mut self) -> Option<u8> {
        let c = *self.file.text.as_bytes().get(self.pos)?;
        self.pos += 1;
        if c == b'\n' {
            self.line += 1;
            self.col = 1;
        } else if c & 0xC0 != 0x80 {
            // Count characters, not UTF-8 continuation bytes.
            self.col += 1;
        }
        Some(c)
    }

    fn peek_char(&self) -> Option<u8> {
        self.file.text.as_bytes().get(self.pos).copied()
    }

    fn lex(&mut self) -> Result<Option<Token>, SceneError> {
        loop {
            let Some(c) = self.peek_char() else {
                return Ok(None);
            };
            if c.is_ascii_whitespace() {
                self.bump();
            } else if c == b'#' {
                while let Some(c) = self.peek_char() {
                    if c == b'\n' {
                        break;
                    }
                    self.bump();
                }
            } else {
                break;
            }
        }
        let (line, col) = (self.line, self.col);
        let start = self.pos;
        let c = self.bump().expect("peeked");
        let tok = match c {
            b'[' => Tok::LBracket,
            b']' => Tok::RBracket,
            b'"' => {
                let mut s: Vec<u8> = Vec::new();
                loop {
                    match self.bump() {
                        None => {
                            return Err(SceneError::at(
                                &self.loc(line, col),
                                "unterminated string: expected a closing '\"' before the end of the file",
                            ))
                        }
                        Some(b'"') => break,
                        Some(b'\n') => {
                            return Err(SceneError::at(
                                &self.loc(line, col),
                                "unterminated string: expected a closing '\"' before the end of the line",
                            ))
                        }
                        Some(b'\\') => match self.bump() {
                            Some(b'n') => s.push(b'\n'),
                            Some(b't') => s.push(b'\t'),
                            Some(other) => s.push(other),
                            None => {
                                return Err(SceneError::at(
                                    &self.loc(line, col),
                                    "unterminated string at the end of the file",
                                ))
                            }
                        },
                        Some(ch) => s.push(ch),
                    }
                }
                Tok::Str(String::from_utf8_lossy(&s).into_owned())
            }
            _ => {
                while let Some(ch) = self.peek_char() {
                    if ch.is_ascii_whitespace()
                        || ch == b'"'
                        || ch == b'['
                        || ch == b']'
                        || ch == b'#'
                    {
                        break;
                    }
                    self.bump();
                }
                let text = &self.file.text[start..self.pos];
                if c.is_ascii_digit() || c == b'-' || c == b'+' || c == b'.' {
                    let plain = text.bytes().all(|b| {
                        b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E')
                    });
                    match text.parse::<f64>() {
                        Ok(v) if plain && v.is_finite() => Tok::Num(v),
                        _ => {
                            return Err(SceneError::at(
                                &self.loc(line, col),
                                format!("bad number '{text}': expected a decimal number such as 1, -0.5, .25 or 1e-3"),
                            ))
                        }
                    }
                } else if c.is_ascii_alphabetic() || c == b'_' {
                    Tok::Ident(text.to_string())
                } else {
                    return Err(SceneError::at(
                        &self.loc(line, col),
                        format!(
                            "unexpected character '{}'",
                            text.chars().next().unwrap_or('?')
                        ),
                    ));
                }
            }
        };
        Ok(Some(Token {
            tok,
            line,
            col,
            file: self.file_index,
        }))
    }
}

/// The token stream over a file and the files it includes: an included file's tokens are
/// spliced in where the `Include` stood (pbrt-v3 lets a directive's parameters continue after
/// an included file ends).
struct Stream {
    files: Vec<Arc<SourceFile>>,
    stack: Vec<(Tokenizer, PathBuf)>,
    peeked: Option<Token>,
    last: Option<Loc>,
}

impl Stream {
    fn new(file: Arc<SourceFile>) -> Stream {
        let canon = std::fs::canonicalize(&file.path).unwrap_or_else(|_| file.path.clone());
        Stream {
            files: vec![file.clone()],
            stack: vec![(Tokenizer::new(file, 0), canon)],
            peeked: None,
            last: None,
        }
    }

    fn lex(&mut self) -> Result<Option<Token>, SceneError> {
        while let Some((tz, _)) = self.stack.last_mut() {
            if let Some(t) = tz.lex()? {
                return Ok(Some(t));
            }
            let (tz, _) = self.stack.pop().expect("non-empty");
            self.last = Some(tz.here());
        }
        Ok(None)
    }

    fn next(&mut self) -> Result<Option<Token>, SceneError> {
        if let Some(t) = self.peeked.take() {
            return Ok(Some(t));
        }
        self.lex()
    }

    fn peek(&mut self) -> Result<Option<&Token>, SceneError> {
        if self.peeked.is_none() {
            self.peeked = self.lex()?;
        }
        Ok(self.peeked.as_ref())
    }

    /// Location of a token.
    fn loc(&self, t: &Token) -> Loc {
        Loc {
            file: self.files[t.file as usize].clone(),
            line: t.line,
            col: t.col,
        }
    }

    /// Where the stream is now (for "found the end of the file").
    fn here(&self) -> Loc {
        match self.stack.last() {
            Some((tz, _)) => tz.here(),
            None => self.last.clone().unwrap_or_else(|| Loc {
                file: self.files[0].clone(),
                line: 1,
                col: 1,
            }),
        }
    }

    fn dir_of(&self, t: &Token) -> PathBuf {
        self.files[t.file as usize]
            .path
            .parent()
            .map(|p| p.to_path_buf())
            .unwrap_or_default()
    }

    fn include(&mut self, file: &str, loc: &Loc, dir: &Path) -> Result<(), SceneError> {
        let path = dir.join(file);
        let canon = std::fs::canonicalize(&path).map_err(|e| {
            SceneError::at(
                loc,
                format!("cannot include '{}': {}", path.display(), io_reason(&e)),
            )
        })?;
        if self.stack.iter().any(|(_, c)| *c == canon) {
            return Err(SceneError::at(
                loc,
                format!(
                    "Include cycle: '{}' includes itself (directly or through other files)",
                    path.display()
                ),
            ));
        }
        if self.stack.len() > 64 {
            return Err(SceneError::at(loc, "Include nested more than 64 deep"));
        }
        let src = read_source(&path).map_err(|e| {
            SceneError::at(
                loc,
                format!("cannot include '{}': {}", path.display(), io_reason(&e)),
            )
        })?;
        self.files.push(src.clone());
        let idx = (self.files.len() - 1) as u32;
        // Tokens already peeked belong after the included file.
        debug_assert!(self.peeked.is_none());
        self.stack.push((Tokenizer::new(src, idx), canon));
        Ok(())
    }
}

/// The transform selection of `ActiveTransform`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActiveKind {
    /// start time only
    Start,
    /// end time only
    End,
    /// both
    All,
}

/// One directive with its arguments.
#[derive(Debug)]
pub enum Directive {
    /// `Identity`
    Identity,
    /// `Translate x y z`
    Translate([f64; 3]),
    /// `Scale x y z`
    Scale([f64; 3]),
    /// `Rotate angle x y z`
    Rotate(f64, [f64; 3]),
    /// `LookAt ex ey ez lx ly lz ux uy uz`
    LookAt([f64; 9]),
    /// `CoordinateSystem "name"`
    CoordinateSystem(String),
    /// `CoordSysTransform "name"`
    CoordSysTransform(String),
    /// `Transform [16 numbers]`
    Transform([f64; 16]),
    /// `ConcatTransform [16 numbers]`
    ConcatTransform([f64; 16]),
    /// `TransformBegin`
    TransformBegin,
    /// `TransformEnd`
    TransformEnd,
    /// `ActiveTransform StartTime|EndTime|All`
    ActiveTransform(ActiveKind),
    /// `TransformTimes start end`
    TransformTimes(f64, f64),
    /// `AttributeBegin`
    AttributeBegin,
    /// `AttributeEnd`
    AttributeEnd,
    /// `ReverseOrientation`
    ReverseOrientation,
    /// `Camera "type" ...`
    Camera(String, ParamSet),
    /// `Film "type" ...`
    Film(String, ParamSet),
    /// `Sampler "type" ...`
    Sampler(String, ParamSet),
    /// `PixelFilter "type" ...`
    PixelFilter(String, ParamSet),
    /// `Integrator "type" ...`
    Integrator(String, ParamSet),
    /// `Accelerator "type" ...`
    Accelerator(String, ParamSet),
    /// `WorldBegin`
    WorldBegin,
    /// `WorldEnd`
    WorldEnd,
    /// `Material "type" ...`
    Material(String, ParamSet),
    /// `MakeNamedMaterial "name" ...`
    MakeNamedMaterial(String, ParamSet),
    /// `NamedMaterial "name"`
    NamedMaterial(String),
    /// `Texture "name" "type" "class" ...`
    Texture {
        /// texture name
        name: String,
        /// float / spectrum
        ty: String,
        /// class (constant, imagemap, ...)
        class: String,
        /// parameters
        params: ParamSet,
    },
    /// `LightSource "type" ...`
    LightSource(String, ParamSet),
    /// `AreaLightSource "type" ...`
    AreaLightSource(String, ParamSet),
    /// `Shape "type" ...`
    Shape(String, ParamSet),
    /// `ObjectBegin "name"`
    ObjectBegin(String),
    /// `ObjectEnd`
    ObjectEnd,
    /// `ObjectInstance "name"`
    ObjectInstance(String),
    /// `MakeNamedMedium "name" ...`
    MakeNamedMedium(String, ParamSet),
    /// `MediumInterface "inside" "outside"`
    MediumInterface(String, String),
}

/// Receives directives from the parser.
pub trait ParserTarget {
    /// Handle one directive. `dir` is the directory of the file it appeared in.
    fn directive(&mut self, d: Directive, loc: &Loc, dir: &Path) -> Result<(), SceneError>;
    /// After a file and its includes were parsed: their texts, in the order read.
    fn sources(&mut self, _texts: &[&str]) {}
}

/// Parse a scene file and everything it includes.
pub fn parse_file(path: &Path, target: &mut dyn ParserTarget) -> Result<(), SceneError> {
    let file = read_source(path).map_err(|e| {
        SceneError::new(format!(
            "cannot read scene file '{}': {}",
            path.display(),
            io_reason(&e)
        ))
    })?;
    parse_all(Stream::new(file), target)
}

/// Parse scene text (for the embedded demo scene and tests); `name` labels locations and
/// `dir` resolves relative paths.
pub fn parse_str(
    text: &str,
    name: &str,
    dir: &Path,
    target: &mut dyn ParserTarget,
) -> Result<(), SceneError> {
    let file = Arc::new(SourceFile {
        path: dir.join(name),
        text: text.to_string(),
    });
    parse_all(Stream::new(file), target)
}

/// A human-readable reason for an I/O error ("file not found" for NotFound).
pub fn io_reason(e: &std::io::Error) -> String {
    if e.kind() == std::io::ErrorKind::NotFound {
        "file not found".to_string()
    } else {
        e.to_string()
    }
}

fn expect_number(tz: &mut Stream, what: &str) -> Result<f64, SceneError> {
    let here = tz.here();
    match tz.next()? {
        Some(Token {
            tok: Tok::Num(v), ..
        }) => Ok(v),
        Some(t) => Err(SceneError::at(
            &tz.loc(&t),
            format!("expected {what} but found {}", describe(&t.tok)),
        )),
        None => Err(SceneError::at(
            &here,
            format!("expected {what} but found the end of the file"),
        )),
    }
}

fn expect_string(tz: &mut Stream, what: &str) -> Result<String, SceneError> {
    let here = tz.here();
    match tz.next()? {
        Some(Token {
            tok: Tok::Str(s), ..
        }) => Ok(s),
        Some(t) => Err(SceneError::at(
            &tz.loc(&t),
            format!(
                "expected {what} (a quoted string) but found {}",
                describe(&t.tok)
            ),
        )),
        None => Err(SceneError::at(
            &here,
            format!("expected {what} but found the end of the file"),
        )),
    }
}

fn numbers<const N: usize>(tz: &mut Stream, what: &str) -> Result<[f64; N], SceneError> {
    let mut out = [0.0; N];
    // Accept the numbers with or without surrounding brackets.
    let bracketed = matches!(
        tz.peek()?,
        Some(Token {
            tok: Tok::LBracket,
            ..
        })
    );
    if bracketed {
        tz.next()?;
    }
    for (i, v) in out.iter_mut().enumerate() {
        *v = expect_number(tz, &format!("{what} (value {} of {N})", i + 1))?;
    }
    if bracketed {
        let here = tz.here();
        match tz.next()? {
            Some(Token {
                tok: Tok::RBracket, ..
            }) => {}
            Some(t) => {
                return Err(SceneError::at(
                    &tz.loc(&t),
                    format!(
                        "expected ']' after {N} values of {what} but found {}",
                        describe(&t.tok)
                    ),
                ))
            }
            None => {
                return Err(SceneError::at(
                    &here,
                    format!("expected ']' after {what} but found the end of the file"),
                ))
            }
        }
    }
    Ok(out)
}

fn parse_params(tz: &mut Stream) -> Result<ParamSet, SceneError> {
    let mut ps = ParamSet::default();
    while let Some(Token {
        tok: Tok::Str(_), ..
    }) = tz.peek()?
    {
        let t = tz.next()?.expect("peeked");
        let loc = tz.loc(&t);
        let Tok::Str(decl) = t.tok else {
            unreachable!()
        };
        let mut words = decl.split_whitespace();
        let (Some(ty_name), Some(name), None) = (words.next(), words.next(), words.next()) else {
            return Err(SceneError::at(
                &loc,
                format!("expected a parameter declaration \"<type> <name>\" but found \"{decl}\""),
            ));
        };
        let ty = ParamType::from_name(ty_name).ok_or_else(|| {
            SceneError::at(
                &loc,
                format!(
                    "unknown parameter type '{ty_name}' (expected integer, float, point2, vector2, point3, vector3, normal, rgb, color, spectrum, blackbody, bool, string or texture)"
                ),
            )
        })?;
        // Values: one bare value or a bracketed list.
        let vloc = tz.here();
        let mut nums = Vec::new();
        let mut strs = Vec::new();
        let mut bools = Vec::new();
        let mut push = |t: Token, tz: &Stream| -> Result<(), SceneError> {
            let loc = tz.loc(&t);
            match t.tok {
                Tok::Num(v) => nums.push(v),
                Tok::Str(s) => strs.push(s),
                Tok::Ident(s) if s == "true" => bools.push(true),
                Tok::Ident(s) if s == "false" => bools.push(false),
                other => {
                    return Err(SceneError::at(
                        &loc,
                        format!(
                            "expected a value of parameter \"{decl}\" but found {}",
                            describe(&other)
                        ),
                    ))
                }
            }
            Ok(())
        };
        match tz.next()? {
            None => {
                return Err(SceneError::at(
                    &vloc,
                    format!(
                        "expected a value for parameter \"{decl}\" but found the end of the file"
                    ),
                ))
            }
            Some(Token {
                tok: Tok::LBracket, ..
            }) => loop {
                let here = tz.here();
                match tz.next()? {
                    None => {
                        let _ = here;
                        return Err(SceneError::at(
                            &loc,
                            format!("missing ']': the values of parameter \"{decl}\" run to the end of the file"),
                        ));
                    }
                    Some(Token {
                        tok: Tok::RBracket, ..
                    }) => break,
                    Some(
                        t @ Token {
                            tok: Tok::Ident(_), ..
                        },
                    ) if !matches!(&t.tok, Tok::Ident(s) if s == "true" || s == "false") => {
                        let s = match &t.tok {
                            Tok::Ident(s) => s.clone(),
                            _ => String::new(),
                        };
                        let found = tz.loc(&t);
                        return Err(SceneError::at(
                            &loc,
                            format!(
                                "missing ']' after the values of parameter \"{decl}\": found the directive '{s}' at line {}",
                                found.line
                            ),
                        ));
                    }
                    Some(t) => push(t, tz)?,
                }
            },
            Some(t) => push(t, tz)?,
        }
        let kinds = [!nums.is_empty(), !strs.is_empty(), !bools.is_empty()]
            .iter()
            .filter(|b| **b)
            .count();
        if kinds > 1 {
            return Err(SceneError::at(
                &loc,
                format!("parameter \"{decl}\" mixes numbers, strings and booleans"),
            ));
        }
        let value = if !nums.is_empty() {
            ParamValue::Nums(nums)
        } else if !strs.is_empty() {
            ParamValue::Strs(strs)
        } else if !bools.is_empty() {
            ParamValue::Bools(bools)
        } else {
            return Err(SceneError::at(
                &loc,
                format!("parameter \"{decl}\" has no values"),
            ));
        };
        let param = Param::new(ty, name.to_string(), value, loc)?;
        ps.push(param);
    }
    Ok(ps)
}

/// Parses the stream, then hands the target the texts of every file read.
fn parse_all(mut tz: Stream, target: &mut dyn ParserTarget) -> Result<(), SceneError> {
    parse_tokens(&mut tz, target)?;
    let texts: Vec<&str> = tz.files.iter().map(|f| f.text.as_str()).collect();
    target.sources(&texts);
    Ok(())
}

fn parse_tokens(tz: &mut Stream, target: &mut dyn ParserTarget) -> Result<(), SceneError> {
    while let Some(t) = tz.next()? {
        let loc = tz.loc(&t);
        let dir = tz.dir_of(&t);
        let name = match t.tok {
            Tok::Ident(s) => s,
            other => {
                return Err(SceneError::at(
                    &loc,
                    format!(
                        "expected a directive (such as Shape or WorldBegin) but found {}",
                        describe(&other)
                    ),
                ))
            }
        };
        let d = match name.as_str() {
            "Identity" => Directive::Identity,
            "Translate" => Directive::Translate(numbers::<3>(tz, "Translate")?),
            "Scale" => Directive::Scale(numbers::<3>(tz, "Scale")?),
            "Rotate" => {
                let v = numbers::<4>(tz, "Rotate")?;
                Directive::Rotate(v[0], [v[1], v[2], v[3]])
            }
            "LookAt" => Directive::LookAt(numbers::<9>(tz, "LookAt")?),
            "CoordinateSystem" => {
                Directive::CoordinateSystem(expect_string(tz, "a coordinate system name")?)
            }
            "CoordSysTransform" => {
                Directive::CoordSysTransform(expect_string(tz, "a coordinate system name")?)
            }
            "Transform" => Directive::Transform(numbers::<16>(tz, "Transform")?),
            "ConcatTransform" => Directive::ConcatTransform(numbers::<16>(tz, "ConcatTransform")?),
            "TransformBegin" => Directive::TransformBegin,
            "TransformEnd" => Directive::TransformEnd,
            "ActiveTransform" => {
                let here = tz.here();
                match tz.next()? {
                    Some(Token {
                        tok: Tok::Ident(s), ..
                    }) if s == "StartTime" => Directive::ActiveTransform(ActiveKind::Start),
                    Some(Token {
                        tok: Tok::Ident(s), ..
                    }) if s == "EndTime" => Directive::ActiveTransform(ActiveKind::End),
                    Some(Token {
                        tok: Tok::Ident(s), ..
                    }) if s == "All" => Directive::ActiveTransform(ActiveKind::All),
                    Some(t) => {
                        return Err(SceneError::at(
                            &tz.loc(&t),
                            format!("expected StartTime, EndTime or All after ActiveTransform but found {}", describe(&t.tok)),
                        ))
                    }
                    None => {
                        return Err(SceneError::at(
                            &here,
                            "expected StartTime, EndTime or All after ActiveTransform but found the end of the file",
                        ))
                    }
                }
            }
            "TransformTimes" => {
                let v = numbers::<2>(tz, "TransformTimes")?;
                Directive::TransformTimes(v[0], v[1])
            }
            "AttributeBegin" => Directive::AttributeBegin,
            "AttributeEnd" => Directive::AttributeEnd,
            "ReverseOrientation" => Directive::ReverseOrientation,
            "WorldBegin" => Directive::WorldBegin,
            "WorldEnd" => Directive::WorldEnd,
            "ObjectEnd" => Directive::ObjectEnd,
            "Camera" | "Film" | "Sampler" | "PixelFilter" | "Integrator" | "Accelerator"
            | "Material" | "MakeNamedMaterial" | "LightSource" | "AreaLightSource" | "Shape"
            | "MakeNamedMedium" => {
                let what = if name == "MakeNamedMaterial" || name == "MakeNamedMedium" {
                    "a name"
                } else {
                    "a type name"
                };
                let ty = expect_string(tz, &format!("{what} after {name}"))?;
                let ps = parse_params(tz)?;
                match name.as_str() {
                    "Camera" => Directive::Camera(ty, ps),
                    "Film" => Directive::Film(ty, ps),
                    "Sampler" => Directive::Sampler(ty, ps),
                    "PixelFilter" => Directive::PixelFilter(ty, ps),
                    "Integrator" => Directive::Integrator(ty, ps),
                    "Accelerator" => Directive::Accelerator(ty, ps),
                    "Material" => Directive::Material(ty, ps),
                    "MakeNamedMaterial" => Directive::MakeNamedMaterial(ty, ps),
                    "LightSource" => Directive::LightSource(ty, ps),
                    "AreaLightSource" => Directive::AreaLightSource(ty, ps),
                    "Shape" => Directive::Shape(ty, ps),
                    _ => Directive::MakeNamedMedium(ty, ps),
                }
            }
            "NamedMaterial" => Directive::NamedMaterial(expect_string(tz, "a material name")?),
            "ObjectBegin" => Directive::ObjectBegin(expect_string(tz, "an object name")?),
            "ObjectInstance" => Directive::ObjectInstance(expect_string(tz, "an object name")?),
            "MediumInterface" => {
                let inside = expect_string(tz, "the inside medium name")?;
                let outside = match tz.peek()? {
                    Some(Token {
                        tok: Tok::Str(_), ..
                    }) => expect_string(tz, "the outside medium name")?,
                    _ => inside.clone(),
                };
                Directive::MediumInterface(inside, outside)
            }
            "Texture" => {
                let tname = expect_string(tz, "a texture name")?;
                let ty = expect_string(tz, "a texture type (\"float\" or \"spectrum\")")?;
                let class = expect_string(tz, "a texture class (such as \"imagemap\")")?;
                let params = parse_params(tz)?;
                Directive::Texture {
                    name: tname,
                    ty,
                    class,
                    params,
                }
            }
            "Include" => {
                let file = expect_string(tz, "a file name after Include")?;
                tz.include(&file, &loc, &dir)?;
                continue;
            }
            other => return Err(SceneError::at(&loc, format!("unknown directive '{other}'"))),
        };
        target.directive(d, &loc, &dir)?;
    }
    Ok(())
}
