//! Files: model reading (JSON pointers on errors) and output folders written as one unit.

use std::collections::BTreeSet;
use std::fs::File;
use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

use crate::error::{bail, Context, Result};
use hb_core::models::file::{inline_files, model_from_value};

pub use crate::jobs::model::Loaded;
use serde_json::Value;

/// The default model file, relative to the workspace root: read from there when it exists
/// (in the repository), else the built-in copy [`DEFAULT_MODEL`] is used under this name.
pub const DEFAULT_CONFIG: &str = "data/bearing.json";

/// The default model, the published benchmark bearing (`data/bearing.json`), built in, so
/// that every command runs from any directory.
pub const DEFAULT_MODEL: &str = include_str!("../../../data/bearing.json");

/// Reads and validates a model file (`hbcont.model`) or a six-field bearing file; the default
/// path [`DEFAULT_CONFIG`], where no such file exists, is the built-in default bearing.
///
/// # Errors
/// Unreadable file, malformed JSON (with line and column), or any model error, naming the
/// JSON pointer of the field and what is allowed.
pub fn read_model(path: &Path) -> Result<Loaded> {
    if path == Path::new(DEFAULT_CONFIG) && std::fs::symlink_metadata(path).is_err() {
        log::info!("model: the built-in default bearing (`{DEFAULT_CONFIG}`)");
        return model_from_text(DEFAULT_MODEL, Path::new(""), DEFAULT_CONFIG);
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read config `{}`", path.display()))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut loaded = model_from_text(&text, &base, &path.display().to_string())?;
    loaded.inputs.insert(0, path.to_path_buf());
    Ok(loaded)
}

/// A model from the text of a model file, its Matrix Market files read relative to `base`;
/// errors name the model as `label` (the file's path, or what the text came from).
///
/// # Errors
/// Malformed JSON (with line and column), an unreadable Matrix Market file, or any model
/// error, naming the JSON pointer of the field and what is allowed.
pub fn model_from_text(text: &str, base: &Path, label: &str) -> Result<Loaded> {
    let inputs = std::cell::RefCell::new(Vec::<PathBuf>::new());
    let read = |rel: &str| -> std::result::Result<String, String> {
        let path = base.join(rel);
        let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
        if !inputs.borrow().contains(&path) {
            inputs.borrow_mut().push(path);
        }
        Ok(text)
    };
    let wrap =
        |e: hb_core::HbError| crate::error::Error::from(e).context(format!("model `{label}`"));
    let mut value: Value = serde_json::from_str(text)
        .map_err(|_| wrap(hb_core::models::file::model_from_str(text, &read).unwrap_err()))?;
    // The model from the file as written (Matrix Market errors name the file and its line),
    // then the value with the files inlined, for rebuilding at other parameter values.
    let model = model_from_value(&value, &read).map_err(wrap)?;
    inline_files(&mut value, &read).map_err(wrap)?;
    let notes = hb_core::models::file::model_notes(&model);
    for n in &notes {
        log::warn!("model `{label}`: {n}");
    }
    Ok(Loaded {
        model,
        label: label.to_string(),
        value,
        inputs: inputs.into_inner(),
        notes,
    })
}

/// Replaces the single file `path` by `bytes` in one step (a temporary file beside it, flushed,
/// renamed over it), for files that live in a folder of their own kind (the schema files).
///
/// # Errors
/// When the temporary cannot be written or renamed.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path.file_name().context("path has no file name")?;
    let tmp = path.with_file_name(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let written = std::fs::write(&tmp, bytes).and_then(|()| File::open(&tmp)?.sync_all());
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write `{}`", tmp.display()));
    }
    std::fs::rename(&tmp, path).with_context(|| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot rename `{}` to `{}`", tmp.display(), path.display())
    })
}

/// An output folder written as one unit.
///
/// [`Staging::claim`] takes the folder for this run before any computation. It resolves the
/// path (a symbolic link to its target, so the link keeps pointing at the new folder), and
/// refuses, before anything is created:
/// * the current directory or one of its ancestors;
/// * a folder that holds a file the run reads (the model file, its Matrix Market files);
/// * an existing path that is not a folder, or a link to nothing;
/// * an existing folder that is not empty, unless it carries the marker [`MARKER`] that
///   hbcont wrote there with the list of its files, and holds nothing else.
///
/// It then creates the missing parents, takes an exclusive lock beside the folder
/// (`.<name>.lock`, released by the system when the process ends, however it ends), removes
/// what killed runs left there (`.<name>.staging-*`, each carrying the marker), and creates the
/// staging folder `.<name>.staging-<pid>` beside the target. Every file goes into the staging
/// folder; [`Staging::commit`] writes the marker with the list of files, flushes every file and
/// the folder to the disk, swaps the staging folder with the target in one
/// `renameat2(RENAME_EXCHANGE)` (Linux), so a reader sees the old folder or the new one, never a
/// mix and never a stale file, and then removes the old one. Dropped uncommitted (a refused or
/// failed run), it removes the staging folder, the lock file and the parents it created.
#[derive(Debug)]
pub struct Staging {
    target: PathBuf,
    staging: PathBuf,
    written: Mutex<BTreeSet<String>>,
    committed: bool,
    // Dropped after the staging folder is removed (fields drop after `Drop::drop`).
    _claim: Claim,
}

/// The lock and the parent folders a claim created; dropped, it removes the lock file (while
/// still holding the lock) and the created parents that are still empty.
#[derive(Debug, Default)]
struct Claim {
    lock: Option<(File, PathBuf)>,
    created: Vec<PathBuf>,
}

impl Drop for Claim {
    fn drop(&mut self) {
        if let Some((file, path)) = self.lock.take() {
            let _ = std::fs::remove_file(&path);
            drop(file);
        }
        for dir in self.created.iter().rev() {
            if std::fs::remove_dir(dir).is_err() {
                break;
            }
        }
    }
}

/// Where a fault-injection test asks the process to die (`HBCONT_FAULT_AT`): `staged` (every
/// file written, before the swap), `swapped` (after the swap, before the old folder is
/// removed).
fn fault(step: &str) {
    if std::env::var("HBCONT_FAULT_AT").is_ok_and(|s| s == step) {
        std::process::abort();
    }
}

/// What to do about a refused output folder, said after every refusal.
const CHOOSE: &str = "give --out a new or empty folder";

impl Staging {
    /// Claims the output folder `target` for this run, which reads the files `inputs` (see
    /// [`Staging`]).
    ///
    /// # Errors
    /// Every refusal of [`Staging`], a parent that cannot be created, or another run holding
    /// the folder; a refused claim leaves nothing behind.
    pub fn claim(target: &Path, inputs: &[PathBuf]) -> Result<Self> {
        let shown = target.display();
        let real = resolve(target)?;
        let name = real
            .file_name()
            .with_context(|| format!("output folder `{shown}` is the root folder: {CHOOSE}"))?
            .to_string_lossy()
            .into_owned();
        let cwd = std::env::current_dir()
            .and_then(std::fs::canonicalize)
            .context("cannot read the current directory")?;
        if cwd.starts_with(&real) {
            bail!(
                "output folder `{shown}` is the current directory or contains it, and the output \
                 folder is replaced as a whole: {CHOOSE}"
            );
        }
        for input in inputs {
            if let Ok(file) = std::fs::canonicalize(input) {
                if file.starts_with(&real) {
                    bail!(
                        "output folder `{shown}` holds `{}`, which this run reads, and the output \
                         folder is replaced as a whole: {CHOOSE}",
                        input.display()
                    );
                }
            }
        }
        match std::fs::symlink_metadata(&real) {
            Ok(m) if !m.is_dir() => {
                bail!("output folder `{shown}` exists and is not a folder: {CHOOSE}")
            }
            // Checked before anything is created; checked again under the lock.
            Ok(_) => check_ours(&real, &shown.to_string())?,
            Err(_) => {}
        }
        let parent = real
            .parent()
            .context("output folder has no parent")?
            .to_path_buf();
        let mut claim = Claim::default();
        create_parents(&parent, &mut claim.created)
            .with_context(|| format!("cannot create output folder `{shown}`"))?;
        let lock_path = parent.join(format!(".{name}.lock"));
        claim.lock = Some((lock(&lock_path, &shown.to_string())?, lock_path));
        // Holding the lock, nothing else writes here: what a killed run left can go.
        let prefix = format!(".{name}.staging-");
        for e in std::fs::read_dir(&parent)
            .with_context(|| format!("cannot read folder `{}`", parent.display()))?
        {
            let p = e?.path();
            let ours = p
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(&prefix))
                && std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_dir())
                && (p.join(MARKER).is_file()
                    || std::fs::read_dir(&p).is_ok_and(|mut d| d.next().is_none()));
            if ours {
                log::info!("removing `{}`, left by a killed run", p.display());
                std::fs::remove_dir_all(&p)
                    .with_context(|| format!("cannot remove `{}`", p.display()))?;
            }
        }
        if real.is_dir() {
            check_ours(&real, &shown.to_string())?;
        }
        let staging = parent.join(format!("{prefix}{}", std::process::id()));
        std::fs::create_dir(&staging)
            .with_context(|| format!("cannot create `{}`", staging.display()))?;
        let out = Self {
            target: real,
            staging,
            written: Mutex::new(BTreeSet::new()),
            committed: false,
            _claim: claim,
        };
        // A staging folder carries the marker from the start, so that a later run knows it
        // for one of its own when this one is killed.
        out.write_marker()?;
        Ok(out)
    }

    /// The target folder (the resolved path: a symbolic link's target).
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Where the file `dest` (in the target folder) is written until the commit, for a writer
    /// that needs a path (PNG encoders).
    ///
    /// # Errors
    /// When `dest` has no file name or names the marker.
    pub fn temp_for(&self, dest: &Path) -> Result<PathBuf> {
        let name = dest
            .file_name()
            .context("output path has no file name")?
            .to_string_lossy()
            .into_owned();
        if name == MARKER {
            bail!("`{MARKER}` is the output folder's marker, not an output file");
        }
        let path = self.staging.join(&name);
        self.written
            .lock()
            .expect("the list of written files")
            .insert(name);
        Ok(path)
    }

    /// Writes `bytes` as the file `dest` of the target folder (into the staging folder).
    ///
    /// # Errors
    /// When the file cannot be written.
    pub fn write(&self, dest: &Path, bytes: &[u8]) -> Result<()> {
        let tmp = self.temp_for(dest)?;
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write `{}`", tmp.display()))
    }

    /// The marker with the list of the files written so far.
    fn write_marker(&self) -> Result<()> {
        let mut text = String::from(MARKER_TEXT);
        for name in self
            .written
            .lock()
            .expect("the list of written files")
            .iter()
        {
            text.push_str(FILE_LINE);
            text.push_str(name);
            text.push('\n');
        }
        let path = self.staging.join(MARKER);
        std::fs::write(&path, text).with_context(|| format!("cannot write `{}`", path.display()))
    }

    /// Puts the staged folder in place of the target in one step, then removes the old one.
    /// Every file and the folder are flushed to the disk before the swap, and the swap after
    /// it, so a power cut leaves the old folder or the new one whole.
    ///
    /// # Errors
    /// When a file cannot be flushed or the folders cannot be swapped.
    pub fn commit(mut self) -> Result<()> {
        self.write_marker()?;
        // Every file flushed at once, each on a thread of its own, so that the disk's waits
        // overlap.
        let mut files = Vec::new();
        for e in std::fs::read_dir(&self.staging)
            .with_context(|| format!("cannot read `{}`", self.staging.display()))?
        {
            files.push(e?.path());
        }
        std::thread::scope(|scope| {
            let flushes: Vec<_> = files
                .iter()
                .map(|p| scope.spawn(move || File::open(p).and_then(|f| f.sync_all())))
                .collect();
            for (p, f) in files.iter().zip(flushes) {
                f.join()
                    .expect("a flush does not panic")
                    .with_context(|| format!("cannot flush `{}`", p.display()))?;
            }
            Ok::<(), crate::error::Error>(())
        })?;
        sync_dir(&self.staging)?;
        fault("staged");
        let parent = self
            .target
            .parent()
            .context("output folder has no parent")?;
        if self.target.exists() {
            swap(&self.staging, &self.target).with_context(|| {
                format!(
                    "cannot swap `{}` into `{}`",
                    self.staging.display(),
                    self.target.display()
                )
            })?;
            sync_dir(parent)?;
            fault("swapped");
            // The staging path now holds the old folder.
            std::fs::remove_dir_all(&self.staging)
                .with_context(|| format!("cannot remove `{}`", self.staging.display()))?;
        } else {
            std::fs::rename(&self.staging, &self.target).with_context(|| {
                format!(
                    "cannot rename `{}` to `{}`",
                    self.staging.display(),
                    self.target.display()
                )
            })?;
            sync_dir(parent)?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// Flushes a folder's entries to the disk.
fn sync_dir(dir: &Path) -> Result<()> {
    File::open(dir)
        .and_then(|f| f.sync_all())
        .with_context(|| format!("cannot flush folder `{}`", dir.display()))
}

/// The absolute path `target` names with every symbolic link resolved: the existing part
/// canonical, the rest taken as written (`..` there removes the component before it, since a
/// folder that does not exist yet is no link).
fn resolve(target: &Path) -> Result<PathBuf> {
    let shown = target.display();
    let mut out = std::env::current_dir().context("cannot read the current directory")?;
    let mut exists = true;
    for c in target.components() {
        match c {
            Component::Prefix(_) | Component::RootDir => out = PathBuf::from(c.as_os_str()),
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            Component::Normal(part) => {
                out.push(part);
                if exists {
                    match std::fs::symlink_metadata(&out) {
                        Ok(_) => {
                            out = std::fs::canonicalize(&out).with_context(|| {
                                format!(
                                    "output folder `{shown}`: `{}` is a symbolic link to nothing: create its target or {CHOOSE}",
                                    out.display()
                                )
                            })?;
                        }
                        Err(_) => exists = false,
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Creates the missing folders down to `dir`, recording each one created (top first).
fn create_parents(dir: &Path, created: &mut Vec<PathBuf>) -> Result<()> {
    let missing: Vec<&Path> = dir
        .ancestors()
        .take_while(|a| std::fs::symlink_metadata(a).is_err())
        .collect();
    if let Some(existing) = dir.ancestors().nth(missing.len()) {
        if !existing.is_dir() {
            bail!("`{}` is a file, not a folder", existing.display());
        }
    }
    for d in missing.into_iter().rev() {
        std::fs::create_dir(d).with_context(|| format!("cannot create `{}`", d.display()))?;
        created.push(d.to_path_buf());
    }
    Ok(())
}

/// Opens and locks the lock file `path` for the output folder `shown`. Runs remove the lock
/// file when they end, so a lock taken on a file that was removed in the meantime is no lock:
/// the file at the path must still be the one locked.
fn lock(path: &Path, shown: &str) -> Result<File> {
    use std::os::unix::fs::MetadataExt;
    for _ in 0..8 {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(path)
            .with_context(|| format!("cannot open lock `{}`", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => bail!(
                "output folder `{shown}` is being written by another run (lock `{}` held): wait \
                 for it or choose another --out",
                path.display()
            ),
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("cannot lock `{}`", path.display()))
            }
        }
        let same = match (file.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
            _ => false,
        };
        if same {
            return Ok(file);
        }
    }
    bail!(
        "output folder `{shown}`: its lock `{}` keeps being replaced by other runs: wait for them or choose another --out",
        path.display()
    )
}

/// The file that marks a folder as written by hbcont, with the list of the files it wrote
/// there (so that a later run may replace the folder, and only when it holds nothing else).
pub const MARKER: &str = ".hbcont-output";
const MARKER_TEXT: &str =
    "This folder is written by hbcont and replaced as a whole by the next run into it.\n\
     It is replaced only while it holds nothing but this file and the files listed here.\n";
const FILE_LINE: &str = "file: ";

/// A folder may be replaced when it is empty, or when it carries hbcont's marker and holds
/// nothing but the files the marker lists; anything else is a user's folder, never replaced.
fn check_ours(target: &Path, shown: &str) -> Result<()> {
    let mut entries = Vec::new();
    for e in std::fs::read_dir(target)
        .with_context(|| format!("cannot read folder `{}`", target.display()))?
    {
        entries.push(e?);
    }
    if entries.is_empty() {
        return Ok(());
    }
    let marker = target.join(MARKER);
    let first_other = || {
        entries
            .iter()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n != MARKER)
            .min()
            .unwrap_or_default()
    };
    let is_file = |p: &Path| std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file());
    if !is_file(&marker) {
        bail!(
            "output folder `{shown}` is not empty and was not written by hbcont (it has no \
             `{MARKER}` marker; it holds `{}`, ...): the output folder is replaced as a whole, so \
             {CHOOSE}",
            first_other()
        );
    }
    let text = std::fs::read_to_string(&marker)
        .with_context(|| format!("cannot read `{}`", marker.display()))?;
    if !text.starts_with(MARKER_TEXT) {
        bail!(
            "output folder `{shown}` was written by an earlier version of hbcont, whose marker \
             does not list its files, so it cannot tell them from yours: remove the folder \
             yourself or {CHOOSE}"
        );
    }
    let listed: BTreeSet<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix(FILE_LINE))
        .collect();
    let mut names: Vec<(String, PathBuf)> = entries
        .iter()
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .collect();
    names.sort();
    for (name, path) in names {
        if name == MARKER {
            continue;
        }
        if !(listed.contains(name.as_str()) && is_file(&path)) {
            bail!(
                "output folder `{shown}` holds `{name}`, which hbcont did not write (its marker \
                 `{MARKER}` does not list it): the output folder is replaced as a whole, so move \
                 the file out or {CHOOSE}"
            );
        }
    }
    Ok(())
}

/// Exchanges two folders atomically (Linux `renameat2(RENAME_EXCHANGE)`). Where the file
/// system refuses it, the target is moved onto the staging path's place first, leaving a moment
/// with no target (never a mixed one).
fn swap(staging: &Path, target: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{renameat_with, RenameFlags, CWD};
        match renameat_with(CWD, staging, CWD, target, RenameFlags::EXCHANGE) {
            Ok(()) => return Ok(()),
            Err(e) => log::info!("RENAME_EXCHANGE refused ({e}); swapping in two renames"),
        }
    }
    let aside = staging.with_extension("old");
    std::fs::rename(target, &aside)?;
    std::fs::rename(staging, target)?;
    std::fs::rename(&aside, staging)
}
