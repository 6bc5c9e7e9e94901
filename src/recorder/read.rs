//! Reading a recording back (for `dina replay`): its text documents, and its scalar time series
//! on the `step` timeline. Uses the decoder of the rerun crate's own `.rrd` format.

use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// `io` is not the error's source, so that a chain of errors does not say it twice.
    #[error("{path}: cannot open the recording ({io}); give the path of a recording written by `dina run --record`")]
    Open { path: String, io: std::io::Error },
    #[error("{path}: not a readable Rerun recording: it does not begin as an .rrd file does; give a file written by `dina run --record`")]
    NotARecording { path: String },
    #[error("{path}: not a readable Rerun recording ({detail})")]
    Decode { path: String, detail: String },
    /// Two runs' files joined into one (`cat a.rrd b.rrd` makes such a file, and the viewer
    /// opens it as two recordings): read as one, their losses would interleave.
    #[error("{path}: holds more than one recording ({first} and {second}), as files joined end to end do; give the recording of one run")]
    Several { path: String, first: String, second: String },
}

/// What `dina replay` needs from a recording.
#[derive(Debug, Default)]
pub struct RecordingContents {
    /// Text documents by entity path (the last one logged at each).
    pub documents: BTreeMap<String, String>,
    /// Scalars by entity path: (step, value) in the order logged.
    pub scalars: BTreeMap<String, Vec<(i64, f64)>>,
    /// Why a message could not be read, when one could not (what came before it is kept).
    pub broken: Option<String>,
    /// Whether the file ends with the footer a recording is closed with: a file cut short does
    /// not, so a broken message in a file that does is damage, not a cut.
    pub closed: bool,
}

/// How a recording is not whole.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Damage {
    /// The file ends before the recording was closed (a copy or a write cut short, or a killed
    /// run): `Some(why)` when its last message is cut in two.
    CutShort(Option<String>),
    /// The file is full length (it ends with its closing footer), but a message in it cannot be
    /// read: its bytes are not the ones written.
    Corrupt(String),
}

impl RecordingContents {
    pub fn damage(&self) -> Option<Damage> {
        match (&self.broken, self.closed) {
            (None, true) => None,
            (broken, false) => Some(Damage::CutShort(broken.clone())),
            (Some(e), true) => Some(Damage::Corrupt(e.clone())),
        }
    }
}

/// How every `.rrd` file begins (its stream header's FourCC).
const RRD_MAGIC: &[u8; 4] = b"RRF2";
/// How a closed `.rrd` file ends: its stream footer's FourCC and identifier, then the number of
/// footers (a u32), so they sit 12 bytes before the end.
const FOOTER_MAGIC: &[u8; 8] = b"RRF2FOOT";

/// The first bytes of the file and whether it ends with the closing footer.
fn frame(file: &mut std::fs::File) -> std::io::Result<([u8; 4], bool)> {
    use std::io::{Read, Seek, SeekFrom};
    let mut head = [0u8; 4];
    let len = file.metadata()?.len();
    if len < 4 {
        return Ok((head, false));
    }
    file.read_exact(&mut head)?;
    let mut tail = [0u8; 8];
    let closed = len >= 4 + 12 && {
        file.seek(SeekFrom::End(-12))?;
        file.read_exact(&mut tail)?;
        &tail == FOOTER_MAGIC
    };
    file.seek(SeekFrom::Start(0))?;
    Ok((head, closed))
}

pub fn read_recording(path: &Path) -> Result<RecordingContents, ReadError> {
    read_with_chunks(path, |_| false).map(|(contents, _)| contents)
}

/// [`read_recording`], also keeping the data chunks of the entities `keep` accepts (by path,
/// with its leading slash), in the order they were written.
pub fn read_with_chunks(
    path: &Path,
    keep: impl Fn(&str) -> bool,
) -> Result<(RecordingContents, Vec<re_chunk::Chunk>), ReadError> {
    let name = path.display().to_string();
    let open = |io| ReadError::Open { path: name.clone(), io };
    let mut file = std::fs::File::open(path).map_err(open)?;
    let (head, closed) = frame(&mut file).map_err(open)?;
    if &head != RRD_MAGIC {
        return Err(ReadError::NotARecording { path: name });
    }
    let decoder = re_log_encoding::DecoderApp::decode_eager(std::io::BufReader::new(file))
        .map_err(|e| ReadError::Decode { path: name.clone(), detail: e.to_string() })?;
    let text = re_chunk::ComponentIdentifier::from("TextDocument:text");
    let scalars = re_chunk::ComponentIdentifier::from("Scalars:scalars");
    let step = re_chunk::TimelineName::from_static_str("step");
    let mut out = RecordingContents { closed, ..Default::default() };
    let mut kept = Vec::new();
    let mut read_any = false;
    let mut recording: Option<re_log_types::StoreId> = None;
    for msg in decoder {
        let msg = match msg {
            Ok(m) => m,
            // A damaged recording still holds what came before the damage.
            Err(e) if read_any => {
                out.broken = Some(e.to_string());
                break;
            }
            Err(e) => return Err(ReadError::Decode { path: name.clone(), detail: e.to_string() }),
        };
        read_any = true;
        let re_log_types::LogMsg::ArrowMsg(store, arrow) = msg else { continue };
        if store.kind() != re_log_types::StoreKind::Recording {
            continue;
        }
        match &recording {
            None => recording = Some(store.clone()),
            Some(first) if *first != store => {
                let id = |s: &re_log_types::StoreId| s.recording_id().to_string();
                return Err(ReadError::Several { path: name, first: id(first), second: id(&store) });
            }
            Some(_) => {}
        }
        let chunk = match re_chunk::Chunk::from_arrow_msg(&arrow) {
            Ok(c) => c,
            Err(e) => {
                out.broken = Some(e.to_string());
                break;
            }
        };
        let entity = chunk.entity_path().to_string();
        for batch in chunk.iter_slices::<String>(text) {
            if let Some(s) = batch.last() {
                out.documents.insert(entity.clone(), s.to_string());
            }
        }
        let times: Vec<i64> = chunk.iter_component_indices(step, scalars).map(|(t, _)| t.as_i64()).collect();
        let values: Vec<f64> = chunk.iter_slices::<f64>(scalars).filter_map(|v| v.first().copied()).collect();
        if !values.is_empty() {
            out.scalars.entry(entity.clone()).or_default().extend(times.into_iter().zip(values));
        }
        if keep(&entity) {
            kept.push(chunk);
        }
    }
    Ok((out, kept))
}
