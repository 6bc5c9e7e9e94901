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

fn err(at: usize, what: &str) -> String {
    format!("byte {at}: {what}")
}

/// Parses a whole pickle.
pub fn parse(data: &[u8]) -> Result<Value, String> {
    let mut stack: Vec<Item> = Vec::new();
    let mut memo: HashMap<u32, Value> = HashMap::new();
    let mut i = 0usize;
    let take = |i: &mut usize, n: usize| -> Result<&[u8], String> {
        let s = data.get(*i..*i + n).ok_or_else(|| err(*i, "the file ends inside an instruction"))?;
        *i += n;
        Ok(s)
    };
    let line = |i: &mut usize| -> Result<String, String> {
        let start = *i;
        let end = data[start..].iter().position(|&b| b == b'\n').ok_or_else(|| err(start, "unterminated line"))?;
        *i = start + end + 1;
        Ok(String::from_utf8_lossy(&data[start..start + end]).into_owned())
    };
    fn pop(stack: &mut Vec<Item>, at: usize) -> Result<Value, String> {
        match stack.pop() {
            Some(Item::Value(v)) => Ok(v),
            _ => Err(err(at, "stack underflow")),
        }
    }
    fn pop_mark(stack: &mut Vec<Item>, at: usize) -> Result<Vec<Value>, String> {
        let mut out = Vec::new();
        loop {
            match stack.pop() {
                Some(Item::Value(v)) => out.push(v),
                Some(Item::Mark) => break,
                None => return Err(err(at, "no mark on the stack")),
            }
        }
        out.reverse();
        Ok(out)
    }
    fn top(stack: &mut [Item], at: usize) -> Result<&mut Value, String> {
        match stack.last_mut() {
            Some(Item::Value(v)) => Ok(v),
            _ => Err(err(at, "stack underflow")),
        }
    }
    loop {
        let at = i;
        let op = *data.get(i).ok_or_else(|| err(i, "the file ends before the pickle's STOP"))?;
        i += 1;
        let u32le = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        match op {
            0x80 => {
                take(&mut i, 1)?;
            } // PROTO
            0x95 => {
                take(&mut i, 8)?;
            } // FRAME
            b'.' => return pop(&mut stack, at),
            b'(' => stack.push(Item::Mark),
            b'N' => stack.push(Item::Value(Value::None)),
            0x88 => stack.push(Item::Value(Value::Bool(true))),
            0x89 => stack.push(Item::Value(Value::Bool(false))),
            b'J' => {
                let b = take(&mut i, 4)?;
                stack.push(Item::Value(Value::Int(i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64)))
            }
            b'K' => {
                let b = take(&mut i, 1)?;
                stack.push(Item::Value(Value::Int(b[0] as i64)))
            }
            b'M' => {
                let b = take(&mut i, 2)?;
                stack.push(Item::Value(Value::Int(u16::from_le_bytes([b[0], b[1]]) as i64)))
            }
            0x8a => {
                let n = take(&mut i, 1)?[0] as usize;
                let b = take(&mut i, n)?;
                if n > 8 {
                    return Err(err(at, "an integer wider than 64 bits"));
                }
                let mut v: i64 = 0;
                for (k, &byte) in b.iter().enumerate() {
                    v |= (byte as i64) << (8 * k);
                }
                if n > 0 && n < 8 && b[n - 1] & 0x80 != 0 {
                    v -= 1i64 << (8 * n);
                }
                stack.push(Item::Value(Value::Int(v)))
            }
            b'I' => {
                let s = line(&mut i)?;
                let v = match s.trim() {
                    "01" => Value::Bool(true),
                    "00" => Value::Bool(false),
                    t => Value::Int(t.parse().map_err(|_| err(at, "bad INT"))?),
                };
                stack.push(Item::Value(v))
            }
            b'L' => {
                let s = line(&mut i)?;
                stack.push(Item::Value(Value::Int(
                    s.trim().trim_end_matches('L').parse().map_err(|_| err(at, "bad LONG"))?,
                )))
            }
            b'G' => {
                let b = take(&mut i, 8)?;
                stack.push(Item::Value(Value::Float(f64::from_be_bytes(b.try_into().unwrap_or([0; 8])))))
            }
            b'F' => {
                let s = line(&mut i)?;
                stack.push(Item::Value(Value::Float(s.trim().parse().map_err(|_| err(at, "bad FLOAT"))?)))
            }
            b'T' | b'B' => {
                let n = u32le(take(&mut i, 4)?) as usize;
                stack.push(Item::Value(Value::Bytes(take(&mut i, n)?.to_vec())))
            }
            b'U' | b'C' => {
                let n = take(&mut i, 1)?[0] as usize;
                stack.push(Item::Value(Value::Bytes(take(&mut i, n)?.to_vec())))
            }
            0x8e => {
                let b = take(&mut i, 8)?;
                let n = u64::from_le_bytes(b.try_into().unwrap_or([0; 8])) as usize;
                stack.push(Item::Value(Value::Bytes(take(&mut i, n)?.to_vec())))
            }
            b'X' => {
                let n = u32le(take(&mut i, 4)?) as usize;
                stack.push(Item::Value(Value::Str(String::from_utf8_lossy(take(&mut i, n)?).into_owned())))
            }
            0x8c => {
                let n = take(&mut i, 1)?[0] as usize;
                stack.push(Item::Value(Value::Str(String::from_utf8_lossy(take(&mut i, n)?).into_owned())))
            }
            b'S' => {
                let s = line(&mut i)?;
                let t = s.trim();
                stack.push(Item::Value(Value::Bytes(t.trim_matches(|c| c == '\'' || c == '"').as_bytes().to_vec())))
            }
            b'V' => {
                let s = line(&mut i)?;
                stack.push(Item::Value(Value::Str(s)))
            }
            b')' => stack.push(Item::Value(Value::Tuple(Vec::new()))),
            b't' => {
                let items = pop_mark(&mut stack, at)?;
                stack.push(Item::Value(Value::Tuple(items)))
            }
            0x85..=0x87 => {
                let n = (op - 0x84) as usize;
                let mut items = Vec::with_capacity(n);
                for _ in 0..n {
                    items.push(pop(&mut stack, at)?);
                }
                items.reverse();
                stack.push(Item::Value(Value::Tuple(items)))
            }
            b']' => stack.push(Item::Value(Value::List(Vec::new()))),
            b'l' => {
                let items = pop_mark(&mut stack, at)?;
                stack.push(Item::Value(Value::List(items)))
            }
            b'}' => stack.push(Item::Value(Value::Dict(Vec::new()))),
            b'd' => {
                let items = pop_mark(&mut stack, at)?;
                let pairs = items.chunks(2).filter(|c| c.len() == 2).map(|c| (c[0].clone(), c[1].clone())).collect();
                stack.push(Item::Value(Value::Dict(pairs)))
            }
            b'a' => {
                let v = pop(&mut stack, at)?;
                match top(&mut stack, at)? {
                    Value::List(l) => l.push(v),
                    _ => return Err(err(at, "APPEND to a non-list")),
                }
            }
            b'e' => {
                let items = pop_mark(&mut stack, at)?;
                match top(&mut stack, at)? {
                    Value::List(l) => l.extend(items),
                    _ => return Err(err(at, "APPENDS to a non-list")),
                }
            }
            b's' => {
                let v = pop(&mut stack, at)?;
                let k = pop(&mut stack, at)?;
                match top(&mut stack, at)? {
                    Value::Dict(d) => d.push((k, v)),
                    _ => return Err(err(at, "SETITEM on a non-dict")),
                }
            }
            b'u' => {
                let items = pop_mark(&mut stack, at)?;
                match top(&mut stack, at)? {
                    Value::Dict(d) => {
                        d.extend(items.chunks(2).filter(|c| c.len() == 2).map(|c| (c[0].clone(), c[1].clone())))
                    }
                    _ => return Err(err(at, "SETITEMS on a non-dict")),
                }
            }
            b'c' => {
                let module = line(&mut i)?;
                let name = line(&mut i)?;
                stack.push(Item::Value(Value::Global(module, name)))
            }
            0x93 => {
                let name = pop(&mut stack, at)?;
                let module = pop(&mut stack, at)?;
                match (module.as_str(), name.as_str()) {
                    (Some(m), Some(n)) => stack.push(Item::Value(Value::Global(m.into(), n.into()))),
                    _ => return Err(err(at, "STACK_GLOBAL without names")),
                }
            }
            b'R' | 0x81 => {
                let args = pop(&mut stack, at)?;
                let class = pop(&mut stack, at)?;
                let args = match args {
                    Value::Tuple(a) => a,
                    other => vec![other],
                };
                stack.push(Item::Value(call(class, args)))
            }
            b'b' => {
                let state = pop(&mut stack, at)?;
                match top(&mut stack, at)? {
                    Value::Object { state: s, .. } => *s = Some(Box::new(state)),
                    _ => return Err(err(at, "BUILD on a value that is not an object")),
                }
            }
            b'q' => {
                let k = take(&mut i, 1)?[0] as u32;
                let v = top(&mut stack, at)?.clone();
                memo.insert(k, v);
            }
            b'r' => {
                let k = u32le(take(&mut i, 4)?);
                let v = top(&mut stack, at)?.clone();
                memo.insert(k, v);
            }
            0x94 => {
                let k = memo.len() as u32;
                let v = top(&mut stack, at)?.clone();
                memo.insert(k, v);
            }
            b'p' => {
                let k: u32 = line(&mut i)?.trim().parse().map_err(|_| err(at, "bad PUT"))?;
                let v = top(&mut stack, at)?.clone();
                memo.insert(k, v);
            }
            b'h' | b'j' | b'g' => {
                let k = match op {
                    b'h' => take(&mut i, 1)?[0] as u32,
                    b'j' => u32le(take(&mut i, 4)?),
                    _ => line(&mut i)?.trim().parse().map_err(|_| err(at, "bad GET"))?,
                };
                let v = memo.get(&k).cloned().ok_or_else(|| err(at, "GET of an unknown memo entry"))?;
                stack.push(Item::Value(v))
            }
            b'0' => {
                stack.pop();
            }
            b'2' => {
                let v = top(&mut stack, at)?.clone();
                stack.push(Item::Value(v))
            }
            _ => return Err(err(at, &format!("unsupported pickle instruction 0x{op:02x}"))),
        }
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
