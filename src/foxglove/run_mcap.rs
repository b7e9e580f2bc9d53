//! `run.mcap`: the run's Foxglove channels ([`super::messages`]) in one MCAP file
//! beside its other outputs, written as the run goes (log times on the run's clock),
//! with `metrics.json` as the last message, so a finished run, a replay or a robot run
//! opens whole in Foxglove or Lichtblick.
//!
//! An observer of the tick loop that only reads: each tick it copies what it shows and
//! a writer thread encodes and writes it; a write error is reported once and ends the
//! file, never the run.

use std::fs::File;
use std::io::BufWriter;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

use anyhow::{Context, Result};
use bevy_app::App;
use crossbeam_channel::{Sender, bounded};

use super::mcap::{Channel, McapWriter, Schema};
use super::messages::{
    FoxgloveMessages, Rates, TOPICS, TickCapture, encode, schema_text, topic_id,
};
use crate::run::hooks::TickObserver;
use crate::run::tick_loop::{LoopReport, TickInfo};
use crate::view::status::SourceKind;

/// The file's name in a run's output folder.
pub const RUN_MCAP: &str = "run.mcap";

/// Ticks the writer may be behind before a tick waits for it.
const QUEUE: usize = 1024;

/// What the writer thread is given.
enum ToWriter {
    Tick(TickCapture),
    /// One message as it is (metrics.json), at this log time.
    Raw(u16, Vec<u8>),
}

/// A `run.mcap` being written.
pub struct RunMcap {
    out_dir: PathBuf,
    messages: FoxgloveMessages,
    source: SourceKind,
    tx: Option<Sender<ToWriter>>,
    writer: Option<JoinHandle<()>>,
}

impl RunMcap {
    /// Creates `run.mcap` in `out_dir` for a run on `source`.
    pub fn create(out_dir: &Path, source: SourceKind) -> Result<Self> {
        std::fs::create_dir_all(out_dir)
            .with_context(|| format!("creating {}", out_dir.display()))?;
        let path = out_dir.join(RUN_MCAP);
        let file = File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        let mut w = McapWriter::new(BufWriter::new(file), "botlab")
            .with_context(|| format!("writing {}", path.display()))?;
        for (id, (topic, name)) in TOPICS.iter().enumerate() {
            let schema_id = w.schema(Schema {
                name: (*name).into(),
                encoding: "jsonschema".into(),
                data: schema_text(id as u16).into_bytes(),
            });
            w.channel(Channel {
                topic: (*topic).into(),
                message_encoding: "json".into(),
                schema_id,
            });
        }
        let (tx, rx) = bounded::<ToWriter>(QUEUE);
        let writer = std::thread::Builder::new()
            .name("run-mcap".into())
            .spawn(move || write_all(w, &path, rx))
            .context("starting the run.mcap writer")?;
        Ok(Self {
            out_dir: out_dir.to_path_buf(),
            messages: FoxgloveMessages::default(),
            source,
            tx: Some(tx),
            writer: Some(writer),
        })
    }

    fn send(&self, m: ToWriter) {
        if let Some(tx) = &self.tx {
            // The writer only goes away after an error it has reported.
            let _ = tx.send(m);
        }
    }
}

/// The writer thread: every message, in order, then the summary.
fn write_all(
    mut w: McapWriter<BufWriter<File>>,
    path: &Path,
    rx: crossbeam_channel::Receiver<ToWriter>,
) {
    let mut last_ns = 0;
    for m in rx {
        let messages = match m {
            ToWriter::Tick(c) => encode(&c)
                .into_iter()
                .map(|(id, ns, json)| (id, ns, json.into_bytes()))
                .collect(),
            ToWriter::Raw(id, data) => vec![(id, last_ns, data)],
        };
        for (id, ns, data) in messages {
            last_ns = ns;
            if let Err(e) = w.message(id, ns, &data) {
                eprintln!("{}: {e}; the file ends here", path.display());
                return;
            }
        }
    }
    let n = w.message_count();
    match w.finish() {
        Ok(_) => {
            let bytes = std::fs::metadata(path).map_or(0, |m| m.len());
            eprintln!(
                "{}: {n} messages, {:.1} MB",
                path.display(),
                bytes as f64 / 1e6
            );
        }
        Err(e) => eprintln!("{}: {e}", path.display()),
    }
}

impl TickObserver for RunMcap {
    fn after_tick(&mut self, app: &mut App, info: &TickInfo) -> ControlFlow<()> {
        let c = self
            .messages
            .capture(app, self.source, info, Rates::default());
        self.send(ToWriter::Tick(c));
        ControlFlow::Continue(())
    }

    fn finished(&mut self, app: &mut App, _report: &LoopReport) {
        if let Some(c) = self.messages.final_map(app) {
            self.send(ToWriter::Tick(c));
        }
        if let Ok(metrics) = std::fs::read(self.out_dir.join("metrics.json"))
            && let Some(id) = topic_id("/metrics")
        {
            self.send(ToWriter::Raw(id, metrics));
        }
        self.tx = None;
        if let Some(h) = self.writer.take() {
            let _ = h.join();
        }
    }
}
