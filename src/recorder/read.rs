//! Reading a recording back (for `dina replay`): its text documents, and its scalar time series
//! on the `step` timeline. Uses the decoder of the rerun crate's own `.rrd` format.

use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: cannot open the recording ({source})")]
    Open { path: String, source: std::io::Error },
    #[error("{path}: not a readable Rerun recording ({detail})")]
    Decode { path: String, detail: String },
}

/// What `dina replay` needs from a recording.
#[derive(Debug, Default)]
pub struct RecordingContents {
    /// Text documents by entity path (the last one logged at each).
    pub documents: BTreeMap<String, String>,
    /// Scalars by entity path: (step, value) in the order logged.
    pub scalars: BTreeMap<String, Vec<(i64, f64)>>,
    /// Why the file ended before its last message was whole (a recording cut short), if it did.
    pub cut_short: Option<String>,
}

pub fn read_recording(path: &Path) -> Result<RecordingContents, ReadError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| ReadError::Open { path: name.clone(), source })?;
    let decoder = re_log_encoding::DecoderApp::decode_eager(std::io::BufReader::new(file))
        .map_err(|e| ReadError::Decode { path: name.clone(), detail: e.to_string() })?;
    let text = re_chunk::ComponentIdentifier::from("TextDocument:text");
    let scalars = re_chunk::ComponentIdentifier::from("Scalars:scalars");
    let step = re_chunk::TimelineName::from_static_str("step");
    let mut out = RecordingContents::default();
    let mut read_any = false;
    for msg in decoder {
        let msg = match msg {
            Ok(m) => m,
            // A recording cut short still holds what came before the cut.
            Err(e) if read_any => {
                out.cut_short = Some(e.to_string());
                break;
            }
            Err(e) => return Err(ReadError::Decode { path: name.clone(), detail: e.to_string() }),
        };
        read_any = true;
        let re_log_types::LogMsg::ArrowMsg(_, arrow) = msg else { continue };
        let chunk = re_chunk::Chunk::from_arrow_msg(&arrow)
            .map_err(|e| ReadError::Decode { path: name.clone(), detail: e.to_string() })?;
        let entity = chunk.entity_path().to_string();
        for batch in chunk.iter_slices::<String>(text) {
            if let Some(s) = batch.last() {
                out.documents.insert(entity.clone(), s.to_string());
            }
        }
        let times: Vec<i64> = chunk.iter_component_indices(step, scalars).map(|(t, _)| t.as_i64()).collect();
        let values: Vec<f64> = chunk.iter_slices::<f64>(scalars).filter_map(|v| v.first().copied()).collect();
        if !values.is_empty() {
            out.scalars.entry(entity).or_default().extend(times.into_iter().zip(values));
        }
    }
    Ok(out)
}
