//! Writing results: every finished file appears atomically (written beside its final
//! name, flushed, then renamed), so a reader or a killed process never sees half of one.

use std::fs;
use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::failure::Failure;

/// Write `bytes` to `path` atomically: a temporary file in the same folder (a name
/// starting with '.', which readers skip), fsync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    if let Some(dir) = dir {
        create_dir(dir)?;
    }
    let name = path
        .file_name()
        .ok_or_else(|| Failure::Io(format!("{} is not a file name", path.display())))?;
    let tmp = path.with_file_name(format!(
        "{}{}",
        temporary_prefix(&name.to_string_lossy()),
        std::process::id()
    ));
    let io = |e: std::io::Error, what: &Path| Failure::Io(format!("{}: {e}", what.display()));
    let mut f = fs::File::create(&tmp).map_err(|e| io(e, &tmp))?;
    f.write_all(bytes).map_err(|e| io(e, &tmp))?;
    f.sync_all().map_err(|e| io(e, &tmp))?;
    drop(f);
    fs::rename(&tmp, path).map_err(|e| io(e, path))
}

/// How the temporary files of [`write_atomic`] for a file `name` begin (the writer's
/// process id follows), so that ones a killed writer left can be found.
pub fn temporary_prefix(name: &str) -> String {
    format!(".{name}.tmp-")
}

/// Remove a file; one that is not there is no error.
pub fn remove_if_present(path: &Path) -> Result<(), Failure> {
    match fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Failure::Io(format!(
            "cannot remove {}: {e}",
            path.display()
        ))),
    }
}

/// Pretty JSON with a final newline; the same value always gives the same bytes.
pub fn json_bytes<T: Serialize>(value: &T) -> Vec<u8> {
    let mut v = serde_json::to_vec_pretty(value).expect("serialisable");
    v.push(b'\n');
    v
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), Failure> {
    write_atomic(path, &json_bytes(value))
}

pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, Failure> {
    let text = fs::read_to_string(path)
        .map_err(|e| Failure::Io(format!("cannot read {}: {e}", path.display())))?;
    serde_json::from_str(&text)
        .map_err(|e| Failure::Io(format!("{} is not valid: {e}", path.display())))
}

pub fn create_dir(dir: &Path) -> Result<(), Failure> {
    fs::create_dir_all(dir)
        .map_err(|e| Failure::Io(format!("cannot create folder {}: {e}", dir.display())))
}

/// Read a numeric CSV with a header line: (header, rows). Empty fields read as NaN.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), Failure> {
    let text = fs::read_to_string(path)
        .map_err(|e| Failure::Io(format!("cannot read {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| Failure::Io(format!("{} is empty", path.display())))?
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let row: Result<Vec<f64>, _> = line
            .split(',')
            .map(|f| {
                let f = f.trim();
                if f.is_empty() {
                    Ok(f64::NAN)
                } else {
                    f.parse::<f64>()
                }
            })
            .collect();
        rows.push(row.map_err(|e| Failure::Io(format!("{} line {}: {e}", path.display(), i + 2)))?);
    }
    Ok((header, rows))
}

/// A sweep's `results.csv` as JSON text: `{"grid", "folder", the counts, "points": [one
/// object per row, keyed by the CSV's header]}`. Empty fields are null, integers and other
/// numbers are numbers, the rest (status, state hash) strings.
pub fn results_json(dir: &Path, grid: &str, counts: &[(&str, usize)]) -> Result<String, Failure> {
    let path = dir.join("results.csv");
    let text = fs::read_to_string(&path)
        .map_err(|e| Failure::Io(format!("cannot read {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let value = |f: &str| -> serde_json::Value {
        if f.is_empty() {
            serde_json::Value::Null
        } else if let Ok(i) = f.parse::<i64>() {
            i.into()
        } else if let Some(x) = f.parse::<f64>().ok().filter(|x| x.is_finite()) {
            x.into()
        } else {
            f.into()
        }
    };
    let points: Vec<serde_json::Value> = lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            let row: serde_json::Map<String, serde_json::Value> = header
                .iter()
                .zip(l.split(','))
                .map(|(k, f)| (k.to_string(), value(f)))
                .collect();
            row.into()
        })
        .collect();
    let mut out = serde_json::Map::new();
    out.insert("grid".into(), grid.into());
    out.insert("folder".into(), dir.display().to_string().into());
    for (k, n) in counts {
        out.insert((*k).into(), (*n).into());
    }
    out.insert("points".into(), points.into());
    Ok(String::from_utf8_lossy(&json_bytes(&out)).into_owned())
}
