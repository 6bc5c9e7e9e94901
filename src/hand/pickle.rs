//! A reader of Python pickles (protocols 0-4) as far as MANO model files need: a small stack
//! machine that builds plain values, and turns the objects it cannot run (numpy arrays, chumpy
//! `Ch`, scipy sparse matrices) into [`Value::Object`]s with their class, arguments and state,
//! for [`super::mano`] to interpret. No Python code is ever run.

use std::collections::HashMap;

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    /// Python 2 `str` and Python 3 `bytes`.
    Bytes(Vec<u8>),
    Str(String),
    Tuple(Vec<Value>),
    List(Vec<Value>),
    Dict(Vec<(Value, Value)>),
    /// A class or function named by module and name.
    Global(String, String),
    /// The result of calling a global, or of `__new__`, with the state BUILD gave it.
    Object {
        class: Box<Value>,
        args: Vec<Value>,
        state: Option<Box<Value>>,
    },
}

impl Value {
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            Value::Bytes(b) => std::str::from_utf8(b).ok(),
            _ => None,
        }
    }

    /// The value at key `k` of a dict.
    pub fn get(&self, k: &str) -> Option<&Value> {
        match self {
            Value::Dict(items) => items.iter().find(|(key, _)| key.as_str() == Some(k)).map(|(_, v)| v),
            _ => None,
        }
    }

    /// `module.name` of an object's class.
    pub fn class_name(&self) -> Option<String> {
        match self {
            Value::Object { class, .. } => match class.as_ref() {
                Value::Global(m, n) => Some(format!("{m}.{n}")),
                _ => None,
            },
            _ => None,
        }
    }
}

enum Item {
    Value(Value),
    Mark,
}

/// Why a pickle could not be read, and at which byte of the file.
#[derive(Debug, thiserror::Error)]
#[error("byte {at}: {problem}")]
pub struct PickleError {
    pub at: usize,
    pub problem: PickleProblem,
}

/// What was wrong at a byte of a pickle.
#[derive(Debug, thiserror::Error)]
pub enum PickleProblem {
    #[error("the file ends before the pickle's STOP")]
    NoStop,
    #[error("the file ends inside an instruction")]
    EndsInInstruction,
    #[error("unterminated line")]
    UnterminatedLine,
    #[error("stack underflow")]
    StackUnderflow,
    #[error("no mark on the stack")]
    NoMark,
    /// A number written as text (INT, LONG, FLOAT) or a memo key (PUT, GET) that does not parse.
    #[error("bad {0}")]
    BadNumber(&'static str),
    #[error("an integer wider than 64 bits")]
    WideInteger,
    #[error("unsupported pickle instruction 0x{0:02x}")]
    Unsupported(u8),
    /// An instruction applied to a value of the wrong kind, in the words of the message.
    #[error("{0}")]
    WrongTarget(&'static str),
    #[error("GET of an unknown memo entry")]
    UnknownMemo,
}

fn err(at: usize, problem: PickleProblem) -> PickleError {
    PickleError { at, problem }
}

/// Parses a whole pickle.
pub fn parse(data: &[u8]) -> Result<Value, PickleError> {
    let mut machine = Machine { data, i: 0, stack: Vec::new(), memo: HashMap::new() };
    loop {
        let at = machine.i;
        let op = *data.get(at).ok_or_else(|| err(at, PickleProblem::NoStop))?;
        machine.i += 1;
        if let Some(value) = machine.step(op, at)? {
            return Ok(value);
        }
    }
}

/// The pickle stack machine: the input and where it is read, the stack, and the memo that
/// PUT fills and GET reads.
struct Machine<'a> {
    data: &'a [u8],
    i: usize,
    stack: Vec<Item>,
    memo: HashMap<u32, Value>,
}

fn u32le(b: &[u8]) -> u32 {
    u32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

/// A flat run of keys and values as pairs; an odd last one is dropped.
fn pairs(items: &[Value]) -> Vec<(Value, Value)> {
    items.chunks(2).filter(|c| c.len() == 2).map(|c| (c[0].clone(), c[1].clone())).collect()
}

impl<'a> Machine<'a> {
    /// Runs instruction `op`, read at byte `at`: the pickle's value once it is STOP. Each
    /// family of instructions has its own method, so this is the table of them.
    fn step(&mut self, op: u8, at: usize) -> Result<Option<Value>, PickleError> {
        match op {
            0x80 => self.skip(1)?, // PROTO
            0x95 => self.skip(8)?, // FRAME
            b'.' => return self.pop(at).map(Some),
            b'(' => self.stack.push(Item::Mark),
            b'N' => self.push(Value::None),
            0x88 => self.push(Value::Bool(true)),
            0x89 => self.push(Value::Bool(false)),
            b'J' | b'K' | b'M' | 0x8a | b'I' | b'L' | b'G' | b'F' => {
                let v = self.number(op, at)?;
                self.push(v)
            }
            b'T' | b'B' | b'U' | b'C' | 0x8e | b'X' | 0x8c | b'S' | b'V' => {
                let v = self.text(op)?;
                self.push(v)
            }
            b')' | b't' | 0x85..=0x87 | b']' | b'l' | b'}' | b'd' => {
                let v = self.collection(op, at)?;
                self.push(v)
            }
            b'a' | b'e' | b's' | b'u' => self.add_to_top(op, at)?,
            b'c' | 0x93 | b'R' | 0x81 | b'b' => self.object(op, at)?,
            b'q' | b'r' | 0x94 | b'p' => self.put(op, at)?,
            b'h' | b'j' | b'g' => self.get(op, at)?,
            b'0' => {
                self.stack.pop();
            }
            b'2' => {
                let v = self.top(at)?.clone();
                self.push(v)
            }
            _ => return Err(err(at, PickleProblem::Unsupported(op))),
        }
        Ok(None)
    }

    /// The next `n` bytes of the input.
    fn take(&mut self, n: usize) -> Result<&'a [u8], PickleError> {
        let s = self.data.get(self.i..self.i + n).ok_or_else(|| err(self.i, PickleProblem::EndsInInstruction))?;
        self.i += n;
        Ok(s)
    }

    fn skip(&mut self, n: usize) -> Result<(), PickleError> {
        self.take(n).map(|_| ())
    }

    /// The input up to the next newline (the text protocol's argument), without it.
    fn line(&mut self) -> Result<String, PickleError> {
        let start = self.i;
        let data = self.data;
        let end = data[start..]
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| err(start, PickleProblem::UnterminatedLine))?;
        self.i = start + end + 1;
        Ok(String::from_utf8_lossy(&data[start..start + end]).into_owned())
    }

    fn push(&mut self, v: Value) {
        self.stack.push(Item::Value(v))
    }

    fn pop(&mut self, at: usize) -> Result<Value, PickleError> {
        match self.stack.pop() {
            Some(Item::Value(v)) => Ok(v),
            _ => Err(err(at, PickleProblem::StackUnderflow)),
        }
    }

    /// The values above the topmost mark, in stack order; the mark is removed too.
    fn pop_mark(&mut self, at: usize) -> Result<Vec<Value>, PickleError> {
        let mut out = Vec::new();
        loop {
            match self.stack.pop() {
                Some(Item::Value(v)) => out.push(v),
                Some(Item::Mark) => break,
                None => return Err(err(at, PickleProblem::NoMark)),
            }
        }
        out.reverse();
        Ok(out)
    }

    fn top(&mut self, at: usize) -> Result<&mut Value, PickleError> {
        match self.stack.last_mut() {
            Some(Item::Value(v)) => Ok(v),
            _ => Err(err(at, PickleProblem::StackUnderflow)),
        }
    }

    /// The integers and floats, binary and text.
    fn number(&mut self, op: u8, at: usize) -> Result<Value, PickleError> {
        Ok(match op {
            b'J' => {
                let b = self.take(4)?;
                Value::Int(i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64)
            }
            b'K' => Value::Int(self.take(1)?[0] as i64),
            b'M' => {
                let b = self.take(2)?;
                Value::Int(u16::from_le_bytes([b[0], b[1]]) as i64)
            }
            0x8a => self.long1(at)?,
            b'I' => match self.line()?.trim() {
                "01" => Value::Bool(true),
                "00" => Value::Bool(false),
                t => Value::Int(t.parse().map_err(|_| err(at, PickleProblem::BadNumber("INT")))?),
            },
            b'L' => Value::Int(
                self.line()?
                    .trim()
                    .trim_end_matches('L')
                    .parse()
                    .map_err(|_| err(at, PickleProblem::BadNumber("LONG")))?,
            ),
            b'G' => Value::Float(f64::from_be_bytes(self.take(8)?.try_into().unwrap_or([0; 8]))),
            b'F' => Value::Float(self.line()?.trim().parse().map_err(|_| err(at, PickleProblem::BadNumber("FLOAT")))?),
            _ => unreachable!("step sends only numbers here"),
        })
    }

    /// LONG1: a little-endian two's-complement integer of up to 8 bytes (Python's ints are
    /// unbounded; wider ones are not a MANO file's).
    fn long1(&mut self, at: usize) -> Result<Value, PickleError> {
        let n = self.take(1)?[0] as usize;
        let b = self.take(n)?;
        if n > 8 {
            return Err(err(at, PickleProblem::WideInteger));
        }
        let mut v: i64 = 0;
        for (k, &byte) in b.iter().enumerate() {
            v |= (byte as i64) << (8 * k);
        }
        if n > 0 && n < 8 && b[n - 1] & 0x80 != 0 {
            v -= 1i64 << (8 * n);
        }
        Ok(Value::Int(v))
    }

    /// The byte strings and text strings, length-prefixed or one line.
    fn text(&mut self, op: u8) -> Result<Value, PickleError> {
        Ok(match op {
            b'T' | b'B' => {
                let n = u32le(self.take(4)?) as usize;
                Value::Bytes(self.take(n)?.to_vec())
            }
            b'U' | b'C' => {
                let n = self.take(1)?[0] as usize;
                Value::Bytes(self.take(n)?.to_vec())
            }
            0x8e => {
                let n = u64::from_le_bytes(self.take(8)?.try_into().unwrap_or([0; 8])) as usize;
                Value::Bytes(self.take(n)?.to_vec())
            }
            b'X' => {
                let n = u32le(self.take(4)?) as usize;
                Value::Str(String::from_utf8_lossy(self.take(n)?).into_owned())
            }
            0x8c => {
                let n = self.take(1)?[0] as usize;
                Value::Str(String::from_utf8_lossy(self.take(n)?).into_owned())
            }
            b'S' => {
                let s = self.line()?;
                Value::Bytes(s.trim().trim_matches(|c| c == '\'' || c == '"').as_bytes().to_vec())
            }
            b'V' => Value::Str(self.line()?),
            _ => unreachable!("step sends only strings here"),
        })
    }

    /// The tuples, lists and dicts made new: empty, from the values above a mark, or (tuples)
    /// from the top one to three values.
    fn collection(&mut self, op: u8, at: usize) -> Result<Value, PickleError> {
        Ok(match op {
            b')' => Value::Tuple(Vec::new()),
            b't' => Value::Tuple(self.pop_mark(at)?),
            0x85..=0x87 => {
                let n = (op - 0x84) as usize;
                let mut items = Vec::with_capacity(n);
                for _ in 0..n {
                    items.push(self.pop(at)?);
                }
                items.reverse();
                Value::Tuple(items)
            }
            b']' => Value::List(Vec::new()),
            b'l' => Value::List(self.pop_mark(at)?),
            b'}' => Value::Dict(Vec::new()),
            b'd' => Value::Dict(pairs(&self.pop_mark(at)?)),
            _ => unreachable!("step sends only new collections here"),
        })
    }

    /// APPEND, APPENDS, SETITEM and SETITEMS: values added to the list or dict on top of the
    /// stack.
    fn add_to_top(&mut self, op: u8, at: usize) -> Result<(), PickleError> {
        match op {
            b'a' => {
                let v = self.pop(at)?;
                match self.top(at)? {
                    Value::List(l) => l.push(v),
                    _ => return Err(err(at, PickleProblem::WrongTarget("APPEND to a non-list"))),
                }
            }
            b'e' => {
                let items = self.pop_mark(at)?;
                match self.top(at)? {
                    Value::List(l) => l.extend(items),
                    _ => return Err(err(at, PickleProblem::WrongTarget("APPENDS to a non-list"))),
                }
            }
            b's' => {
                let v = self.pop(at)?;
                let k = self.pop(at)?;
                match self.top(at)? {
                    Value::Dict(d) => d.push((k, v)),
                    _ => return Err(err(at, PickleProblem::WrongTarget("SETITEM on a non-dict"))),
                }
            }
            b'u' => {
                let items = self.pop_mark(at)?;
                match self.top(at)? {
                    Value::Dict(d) => d.extend(pairs(&items)),
                    _ => return Err(err(at, PickleProblem::WrongTarget("SETITEMS on a non-dict"))),
                }
            }
            _ => unreachable!("step sends only additions here"),
        }
        Ok(())
    }

    /// GLOBAL and STACK_GLOBAL (a class named), REDUCE and NEWOBJ (it called, symbolically) and
    /// BUILD (the state given to the object on top).
    fn object(&mut self, op: u8, at: usize) -> Result<(), PickleError> {
        match op {
            b'c' => {
                let module = self.line()?;
                let name = self.line()?;
                self.push(Value::Global(module, name))
            }
            0x93 => {
                let name = self.pop(at)?;
                let module = self.pop(at)?;
                match (module.as_str(), name.as_str()) {
                    (Some(m), Some(n)) => self.push(Value::Global(m.into(), n.into())),
                    _ => return Err(err(at, PickleProblem::WrongTarget("STACK_GLOBAL without names"))),
                }
            }
            b'R' | 0x81 => {
                let args = self.pop(at)?;
                let class = self.pop(at)?;
                let args = match args {
                    Value::Tuple(a) => a,
                    other => vec![other],
                };
                self.push(call(class, args))
            }
            b'b' => {
                let state = self.pop(at)?;
                match self.top(at)? {
                    Value::Object { state: s, .. } => *s = Some(Box::new(state)),
                    _ => return Err(err(at, PickleProblem::WrongTarget("BUILD on a value that is not an object"))),
                }
            }
            _ => unreachable!("step sends only globals and objects here"),
        }
        Ok(())
    }

    /// PUT, BINPUT, LONG_BINPUT and MEMOIZE: the top value kept in the memo under a key.
    fn put(&mut self, op: u8, at: usize) -> Result<(), PickleError> {
        let k = match op {
            b'q' => self.take(1)?[0] as u32,
            b'r' => u32le(self.take(4)?),
            0x94 => self.memo.len() as u32,
            b'p' => self.line()?.trim().parse().map_err(|_| err(at, PickleProblem::BadNumber("PUT")))?,
            _ => unreachable!("step sends only memo puts here"),
        };
        let v = self.top(at)?.clone();
        self.memo.insert(k, v);
        Ok(())
    }

    /// GET, BINGET and LONG_BINGET: a memo entry pushed again.
    fn get(&mut self, op: u8, at: usize) -> Result<(), PickleError> {
        let k = match op {
            b'h' => self.take(1)?[0] as u32,
            b'j' => u32le(self.take(4)?),
            b'g' => self.line()?.trim().parse().map_err(|_| err(at, PickleProblem::BadNumber("GET")))?,
            _ => unreachable!("step sends only memo gets here"),
        };
        let v = self.memo.get(&k).cloned().ok_or_else(|| err(at, PickleProblem::UnknownMemo))?;
        self.push(v);
        Ok(())
    }
}

/// Calls a global on arguments, symbolically. Two calls are evaluated because Python 3 pickles
/// bytes through them: `_codecs.encode(text, 'latin1')` and `copy_reg._reconstructor`.
fn call(class: Value, args: Vec<Value>) -> Value {
    if let Value::Global(m, n) = &class {
        if m == "_codecs" && n == "encode" {
            if let Some(Value::Str(s)) = args.first() {
                return Value::Bytes(s.chars().map(|c| c as u32 as u8).collect());
            }
        }
        if (m == "copy_reg" || m == "copyreg") && n == "_reconstructor" {
            if let Some(cls) = args.first() {
                return Value::Object { class: Box::new(cls.clone()), args: Vec::new(), state: None };
            }
        }
        if (m == "__builtin__" || m == "builtins") && (n == "bytearray" || n == "bytes") {
            if let Some(Value::Bytes(b)) = args.first() {
                return Value::Bytes(b.clone());
            }
        }
    }
    Value::Object { class: Box::new(class), args, state: None }
}
