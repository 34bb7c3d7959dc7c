//! ISO 10303-21 ("Part 21") exchange-file syntax: entity instances and their parameters.
//!
//! A hand-written reader rather than ruststep's: it keeps the line of every instance so errors can
//! name both the entity id and where it is, it never panics on malformed input, and it is a
//! single pass over the bytes (a 2 MB file parses in a few milliseconds).

use std::collections::HashMap;
use std::fmt;

/// One parameter of an entity record.
#[derive(Clone, Debug, PartialEq)]
pub enum Param {
    /// `$`: omitted.
    Null,
    /// `*`: derived.
    Derived,
    Ref(u64),
    Int(i64),
    Real(f64),
    Str(String),
    /// `.NAME.`
    Enum(String),
    /// `"..."` binary, kept as text.
    Bin(String),
    List(Vec<Param>),
    /// `NAME(param)`, e.g. `LENGTH_MEASURE(1.0)`.
    Typed(String, Box<Param>),
}

impl Param {
    pub fn describe(&self) -> String {
        match self {
            Param::Null => "$".into(),
            Param::Derived => "*".into(),
            Param::Ref(r) => format!("#{r}"),
            Param::Int(i) => i.to_string(),
            Param::Real(r) => r.to_string(),
            Param::Str(s) => format!("'{s}'"),
            Param::Enum(e) => format!(".{e}."),
            Param::Bin(b) => format!("\"{b}\""),
            Param::List(l) => format!("list of {}", l.len()),
            Param::Typed(n, _) => format!("{n}(...)"),
        }
    }
}

/// `NAME(params)`: one record; a complex instance has several.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    pub name: String,
    pub params: Vec<Param>,
}

/// `#id = ...;`
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    pub id: u64,
    /// 1-based line of the `#id`.
    pub line: u32,
    pub records: Vec<Record>,
    /// Written as `(A(...) B(...))`.
    pub complex: bool,
}

impl Instance {
    /// The record of that name (simple instance: its only record).
    pub fn record(&self, name: &str) -> Option<&Record> {
        self.records.iter().find(|r| r.name == name)
    }
    pub fn has(&self, name: &str) -> bool {
        self.record(name).is_some()
    }
    /// Name for messages: `ADVANCED_FACE` or `(BOUNDED_SURFACE B_SPLINE_SURFACE ...)`.
    pub fn type_name(&self) -> String {
        if self.complex {
            let names: Vec<&str> = self.records.iter().map(|r| r.name.as_str()).collect();
            format!("({})", names.join(" "))
        } else {
            self.records
                .first()
                .map(|r| r.name.clone())
                .unwrap_or_default()
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct StepFile {
    pub header: Vec<Record>,
    pub instances: HashMap<u64, Instance>,
    /// Instance ids in file order.
    pub order: Vec<u64>,
    /// Line of the (first) DATA keyword.
    pub data_line: u32,
}

impl StepFile {
    pub fn get(&self, id: u64) -> Option<&Instance> {
        self.instances.get(&id)
    }
    /// Schema names from FILE_SCHEMA.
    pub fn schemas(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(r) = self.header.iter().find(|r| r.name == "FILE_SCHEMA") {
            collect_strings(&r.params, &mut out);
        }
        out
    }
    /// Originating system and preprocessor from FILE_NAME.
    pub fn originating_system(&self) -> String {
        if let Some(r) = self.header.iter().find(|r| r.name == "FILE_NAME") {
            let get = |i: usize| match r.params.get(i) {
                Some(Param::Str(s)) => s.clone(),
                _ => String::new(),
            };
            let (pre, sys) = (get(4), get(5));
            return [sys, pre]
                .into_iter()
                .filter(|s| !s.is_empty())
                .collect::<Vec<_>>()
                .join(" / ");
        }
        String::new()
    }
    /// Instances whose (any) record has this name, in file order.
    pub fn all_of<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Instance> + 'a {
        self.order
            .iter()
            .filter_map(move |id| self.instances.get(id))
            .filter(move |i| i.has(name))
    }
}

fn collect_strings(ps: &[Param], out: &mut Vec<String>) {
    for p in ps {
        match p {
            Param::Str(s) => out.push(s.clone()),
            Param::List(l) => collect_strings(l, out),
            _ => {}
        }
    }
}

/// A syntax error: where and what.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    pub line: u32,
    /// The instance being read, if any.
    pub entity: Option<u64>,
    pub message: String,
}

impl fmt::Display for SyntaxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.entity {
            Some(id) => write!(f, "line {}: entity #{}: {}", self.line, id, self.message),
            None => write!(f, "line {}: {}", self.line, self.message),
        }
    }
}

/// Deepest list nesting accepted (real files use 3; the limit keeps hostile input from
/// exhausting the stack).
const MAX_DEPTH: usize = 64;

struct Lexer<'a> {
    s: &'a [u8],
    pos: usize,
    line: u32,
    entity: Option<u64>,
}

impl<'a> Lexer<'a> {
    fn err<T>(&self, msg: impl Into<String>) -> Result<T, SyntaxError> {
        Err(SyntaxError {
            line: self.line,
            entity: self.entity,
            message: msg.into(),
        })
    }

    /// Skip whitespace and comments.
    fn skip(&mut self) -> Result<(), SyntaxError> {
        loop {
            match self.s.get(self.pos) {
                Some(b'\n') => {
                    self.line += 1;
                    self.pos += 1;
                }
                Some(c) if c.is_ascii_whitespace() => self.pos += 1,
                Some(b'/') if self.s.get(self.pos + 1) == Some(&b'*') => {
                    let start_line = self.line;
                    self.pos += 2;
                    loop {
                        match self.s.get(self.pos) {
                            None => {
                                self.line = start_line;
                                return self.err("unterminated comment");
                            }
                            Some(b'*') if self.s.get(self.pos + 1) == Some(&b'/') => {
                                self.pos += 2;
                                break;
                            }
                            Some(b'\n') => {
                                self.line += 1;
                                self.pos += 1;
                            }
                            _ => self.pos += 1,
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    fn peek(&mut self) -> Result<Option<u8>, SyntaxError> {
        self.skip()?;
        Ok(self.s.get(self.pos).copied())
    }

    fn expect(&mut self, c: u8) -> Result<(), SyntaxError> {
        match self.peek()? {
            Some(x) if x == c => {
                self.pos += 1;
                Ok(())
            }
            Some(x) => self.err(format!(
                "expected '{}', found '{}'",
                c as char,
                printable(x)
            )),
            None => self.err(format!("expected '{}', found end of file", c as char)),
        }
    }

    fn keyword(&mut self) -> Result<String, SyntaxError> {
        self.skip()?;
        let start = self.pos;
        if self.s.get(self.pos) == Some(&b'!') {
            self.pos += 1;
        }
        while let Some(c) = self.s.get(self.pos) {
            if c.is_ascii_alphanumeric() || *c == b'_' || *c == b'-' {
                self.pos += 1;
            } else {
                break;
            }
        }
        if self.pos == start {
            return match self.s.get(self.pos) {
                Some(c) => self.err(format!("expected a keyword, found '{}'", printable(*c))),
                None => self.err("expected a keyword, found end of file"),
            };
        }
        Ok(String::from_utf8_lossy(&self.s[start..self.pos]).to_ascii_uppercase())
    }

    fn integer_after_hash(&mut self) -> Result<u64, SyntaxError> {
        let start = self.pos;
        while let Some(c) = self.s.get(self.pos) {
            if c.is_ascii_digit() {
                self.pos += 1;
            } else {
                break;
            }
        }
        let txt = std::str::from_utf8(&self.s[start..self.pos]).unwrap_or("");
        match txt.parse::<u64>() {
            Ok(v) => Ok(v),
            Err(_) => self.err(format!("bad entity reference '#{txt}'")),
        }
    }

    fn string(&mut self) -> Result<String, SyntaxError> {
        // at the opening quote
        self.pos += 1;
        let mut raw = Vec::new();
        loop {
            match self.s.get(self.pos) {
                None => return self.err("unterminated string"),
                Some(b'\'') => {
                    if self.s.get(self.pos + 1) == Some(&b'\'') {
                        raw.push(b'\'');
                        self.pos += 2;
                    } else {
                        self.pos += 1;
                        break;
                    }
                }
                Some(b'\n') => {
                    self.line += 1;
                    self.pos += 1;
                }
                Some(b'\r') => self.pos += 1,
                Some(c) => {
                    raw.push(*c);
                    self.pos += 1;
                }
            }
        }
        Ok(decode_string(&raw))
    }

    fn number(&mut self) -> Result<Param, SyntaxError> {
        let start = self.pos;
        if matches!(self.s.get(self.pos), Some(b'+') | Some(b'-')) {
            self.pos += 1;
        }
        let mut real = false;
        while let Some(c) = self.s.get(self.pos) {
            match c {
                b'0'..=b'9' => self.pos += 1,
                b'.' => {
                    real = true;
                    self.pos += 1
                }
                b'E' | b'e' => {
                    real = true;
                    self.pos += 1;
                    if matches!(self.s.get(self.pos), Some(b'+') | Some(b'-')) {
                        self.pos += 1;
                    }
                }
                _ => break,
            }
        }
        let txt = std::str::from_utf8(&self.s[start..self.pos]).unwrap_or("");
        if !real && let Ok(i) = txt.parse::<i64>() {
            return Ok(Param::Int(i));
        }
        // Rust does not accept "1." followed by "E": normalise "1.E-5" -> "1.0E-5".
        let fixed = txt.replace(".E", ".0E").replace(".e", ".0e");
        match fixed.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Param::Real(v)),
            Ok(_) => self.err(format!("number out of range '{txt}'")),
            Err(_) => self.err(format!("bad number '{txt}'")),
        }
    }

    fn param(&mut self, depth: usize) -> Result<Param, SyntaxError> {
        if depth > MAX_DEPTH {
            return self.err("parameter lists nested too deeply");
        }
        match self.peek()? {
            None => self.err("unexpected end of file in parameters"),
            Some(b'$') => {
                self.pos += 1;
                Ok(Param::Null)
            }
            Some(b'*') => {
                self.pos += 1;
                Ok(Param::Derived)
            }
            Some(b'#') => {
                self.pos += 1;
                Ok(Param::Ref(self.integer_after_hash()?))
            }
            Some(b'\'') => Ok(Param::Str(self.string()?)),
            Some(b'"') => {
                self.pos += 1;
                let start = self.pos;
                while let Some(c) = self.s.get(self.pos) {
                    if *c == b'"' {
                        break;
                    }
                    self.pos += 1;
                }
                if self.pos >= self.s.len() {
                    return self.err("unterminated binary");
                }
                let b = String::from_utf8_lossy(&self.s[start..self.pos]).into_owned();
                self.pos += 1;
                Ok(Param::Bin(b))
            }
            Some(b'.') => {
                // enumeration .NAME. (a number cannot start with '.')
                self.pos += 1;
                let start = self.pos;
                while let Some(c) = self.s.get(self.pos) {
                    if c.is_ascii_alphanumeric() || *c == b'_' {
                        self.pos += 1;
                    } else {
                        break;
                    }
                }
                let name = String::from_utf8_lossy(&self.s[start..self.pos]).to_ascii_uppercase();
                if self.s.get(self.pos) != Some(&b'.') {
                    return self.err(format!("bad enumeration '.{name}'"));
                }
                self.pos += 1;
                Ok(Param::Enum(name))
            }
            Some(b'(') => Ok(Param::List(self.list(depth + 1)?)),
            Some(c) if c.is_ascii_digit() || c == b'-' || c == b'+' => self.number(),
            Some(c) if c.is_ascii_alphabetic() || c == b'!' => {
                let name = self.keyword()?;
                self.expect(b'(')?;
                let inner = self.param(depth + 1)?;
                self.expect(b')')?;
                Ok(Param::Typed(name, Box::new(inner)))
            }
            Some(c) => self.err(format!("unexpected '{}' in parameters", printable(c))),
        }
    }

    /// `( p, p, ... )` — at the opening parenthesis.
    fn list(&mut self, depth: usize) -> Result<Vec<Param>, SyntaxError> {
        self.expect(b'(')?;
        let mut out = Vec::new();
        if self.peek()? == Some(b')') {
            self.pos += 1;
            return Ok(out);
        }
        loop {
            out.push(self.param(depth)?);
            match self.peek()? {
                Some(b',') => self.pos += 1,
                Some(b')') => {
                    self.pos += 1;
                    return Ok(out);
                }
                Some(c) => {
                    return self.err(format!("expected ',' or ')', found '{}'", printable(c)));
                }
                None => return self.err("unexpected end of file in a parameter list"),
            }
        }
    }

    fn record(&mut self) -> Result<Record, SyntaxError> {
        let name = self.keyword()?;
        let params = self.list(1)?;
        Ok(Record { name, params })
    }
}

fn printable(c: u8) -> String {
    if c.is_ascii_graphic() {
        (c as char).to_string()
    } else {
        format!("\\x{c:02x}")
    }
}

/// Decode Part 21 string escapes (`\X\hh`, `\X2\hhhh...\X0\`, `\X4\`, `\S\c`, `\\`); unknown
/// escapes are kept as written.
fn decode_string(raw: &[u8]) -> String {
    let s = String::from_utf8_lossy(raw);
    if !s.contains('\\') {
        return s.into_owned();
    }
    let b = s.as_bytes();
    let mut out = String::new();
    let mut i = 0;
    let hex = |h: &[u8]| {
        std::str::from_utf8(h)
            .ok()
            .and_then(|t| u32::from_str_radix(t, 16).ok())
    };
    while i < b.len() {
        if b[i] == b'\\' {
            if b[i..].starts_with(b"\\X\\") && i + 5 <= b.len() {
                if let Some(c) = hex(&b[i + 3..i + 5]).and_then(char::from_u32) {
                    out.push(c);
                    i += 5;
                    continue;
                }
            } else if b[i..].starts_with(b"\\X2\\") || b[i..].starts_with(b"\\X4\\") {
                let w = if b[i + 2] == b'2' { 4 } else { 8 };
                let mut j = i + 4;
                let mut units: Vec<u16> = Vec::new();
                let mut chars = String::new();
                while j + w <= b.len() && !b[j..].starts_with(b"\\X0\\") {
                    match hex(&b[j..j + w]) {
                        Some(v) if w == 4 => units.push(v as u16),
                        Some(v) => chars.extend(char::from_u32(v)),
                        None => break,
                    }
                    j += w;
                }
                if b[j..].starts_with(b"\\X0\\") {
                    out.push_str(&String::from_utf16_lossy(&units));
                    out.push_str(&chars);
                    i = j + 4;
                    continue;
                }
            } else if b[i..].starts_with(b"\\\\") {
                out.push('\\');
                i += 2;
                continue;
            } else if b[i..].starts_with(b"\\S\\") && i + 3 < b.len() {
                // \S\c: c + 128, for an ASCII c; before anything else (a UTF-8 character in
                // the file) the escape is dropped and the character kept whole, so `i` stays
                // on a character boundary.
                if b[i + 3].is_ascii() {
                    out.push(char::from_u32(b[i + 3] as u32 + 128).unwrap_or('?'));
                    i += 4;
                } else {
                    i += 3;
                }
                continue;
            }
        }
        // Copy one UTF-8 character.
        let ch = s[i..].chars().next().unwrap_or('?');
        out.push(ch);
        i += ch.len_utf8();
    }
    out
}

/// Parse a whole exchange file.
pub fn parse(text: &str) -> Result<StepFile, SyntaxError> {
    let mut lx = Lexer {
        s: text.as_bytes(),
        pos: 0,
        line: 1,
        entity: None,
    };
    // Optional UTF-8 BOM.
    if lx.s.starts_with(&[0xEF, 0xBB, 0xBF]) {
        lx.pos = 3;
    }
    let magic = lx.keyword()?;
    if magic != "ISO-10303-21" {
        return lx.err(format!(
            "not a STEP Part 21 file (starts with '{magic}', expected 'ISO-10303-21;')"
        ));
    }
    lx.expect(b';')?;
    let mut file = StepFile::default();
    let mut saw_data = false;
    loop {
        let kw = match lx.peek()? {
            None => return lx.err("missing END-ISO-10303-21"),
            Some(_) => lx.keyword()?,
        };
        match kw.as_str() {
            "HEADER" => {
                lx.expect(b';')?;
                loop {
                    if lx.peek()? == Some(b'E') {
                        let save = (lx.pos, lx.line);
                        if lx.keyword()? == "ENDSEC" {
                            lx.expect(b';')?;
                            break;
                        }
                        (lx.pos, lx.line) = save;
                    }
                    let r = lx.record()?;
                    lx.expect(b';')?;
                    file.header.push(r);
                }
            }
            "DATA" => {
                if !saw_data {
                    file.data_line = lx.line;
                }
                saw_data = true;
                // DATA; or DATA('name', (schema));
                if lx.peek()? == Some(b'(') {
                    lx.list(1)?;
                }
                lx.expect(b';')?;
                loop {
                    match lx.peek()? {
                        Some(b'#') => {}
                        Some(_) => {
                            let kw = lx.keyword()?;
                            if kw == "ENDSEC" {
                                lx.expect(b';')?;
                                break;
                            }
                            return lx.err(format!(
                                "expected an entity instance '#n = ...;' or ENDSEC, found '{kw}'"
                            ));
                        }
                        None => return lx.err("missing ENDSEC at the end of the DATA section"),
                    }
                    let line = lx.line;
                    lx.pos += 1;
                    let id = lx.integer_after_hash()?;
                    lx.entity = Some(id);
                    lx.expect(b'=')?;
                    let (records, complex) = if lx.peek()? == Some(b'(') {
                        lx.pos += 1;
                        let mut v = Vec::new();
                        while lx.peek()? != Some(b')') {
                            if lx.peek()?.is_none() {
                                return lx.err("unexpected end of file in a complex instance");
                            }
                            v.push(lx.record()?);
                        }
                        lx.pos += 1;
                        if v.is_empty() {
                            return lx.err("complex instance without any record");
                        }
                        (v, true)
                    } else {
                        (vec![lx.record()?], false)
                    };
                    lx.expect(b';')?;
                    if file.instances.contains_key(&id) {
                        return lx.err(format!("entity #{id} is defined twice"));
                    }
                    lx.entity = None;
                    file.order.push(id);
                    file.instances.insert(
                        id,
                        Instance {
                            id,
                            line,
                            records,
                            complex,
                        },
                    );
                }
            }
            "END-ISO-10303-21" => {
                lx.expect(b';')?;
                break;
            }
            other => {
                return lx.err(format!(
                    "unexpected '{other}' (expected HEADER, DATA or END-ISO-10303-21)"
                ));
            }
        }
    }
    if !saw_data {
        return lx.err("no DATA section");
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('x'),'2;1');\nFILE_NAME('a.stp','2020',('me'),(''),'pre','sys','');\nFILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));\nENDSEC;\nDATA;\n/* comment */\n#1=CARTESIAN_POINT('',(0.,1.E-3,-2.5E+01));\n#2 = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );\n#3=MEASURE(LENGTH_MEASURE(2.54E1),#2,$,'it''s');\nENDSEC;\nEND-ISO-10303-21;\n";

    #[test]
    fn parses_simple_and_complex() {
        let f = parse(SMALL).unwrap();
        assert_eq!(f.instances.len(), 3);
        let p = f.get(1).unwrap();
        assert_eq!(p.line, 9);
        assert_eq!(
            p.records[0].params[1],
            Param::List(vec![
                Param::Real(0.0),
                Param::Real(1e-3),
                Param::Real(-25.0)
            ])
        );
        let u = f.get(2).unwrap();
        assert!(u.complex && u.has("SI_UNIT"));
        assert_eq!(
            u.record("SI_UNIT").unwrap().params[0],
            Param::Enum("MILLI".into())
        );
        let m = f.get(3).unwrap();
        assert_eq!(
            m.records[0].params[0],
            Param::Typed("LENGTH_MEASURE".into(), Box::new(Param::Real(25.4)))
        );
        assert_eq!(m.records[0].params[3], Param::Str("it's".into()));
        assert_eq!(
            f.schemas(),
            vec!["AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }".to_string()]
        );
        assert_eq!(f.originating_system(), "sys / pre");
    }

    #[test]
    fn errors_name_line_and_entity() {
        let bad = SMALL.replace("#3=MEASURE(", "#3=MEASURE((");
        let e = parse(&bad).unwrap_err();
        assert_eq!(e.entity, Some(3));
        assert_eq!(e.line, 11);
        let e = parse("ISO-10303-21;\nDATA;\n#5=A(1,2);\n#5=B();\nENDSEC;\nEND-ISO-10303-21;")
            .unwrap_err();
        assert!(e.message.contains("twice"), "{e}");
        assert!(parse("hello").is_err());
        assert!(parse("").is_err());
        let deep = format!(
            "ISO-10303-21;\nDATA;\n#1=A({}1{});\nENDSEC;\nEND-ISO-10303-21;",
            "(".repeat(500),
            ")".repeat(500)
        );
        assert!(parse(&deep).is_err());
    }

    #[test]
    fn decodes_escapes() {
        assert_eq!(decode_string(b"a\\X\\E9b"), "a\u{e9}b");
        assert_eq!(decode_string(b"\\X2\\00C400D6\\X0\\"), "\u{c4}\u{d6}");
        assert_eq!(decode_string(b"a\\S\\Db"), "a\u{c4}b");
        // \S\ before a multi-byte character: the character survives, no panic.
        assert_eq!(decode_string("x\\S\\\u{e9}y".as_bytes()), "x\u{e9}y");
        assert_eq!(decode_string(b"\\S\\"), "\\S\\");
    }
}
