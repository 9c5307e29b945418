//! A session streamed to a viewer while it runs (`tandem run ... --view`).

use crate::blueprint::{Layout, SceneView};
use crate::logger::{Out, Paths, SessionLogger};
use crate::{ConversionStats, Sink, ViewOptions, ViewerError, open_stream};
use rerun::RecordingStream;
use std::ops::ControlFlow;
use tandem_model::EnvironmentModel;
use tandem_session::{BoxError, TickSink};
use tandem_session::{SessionCounters, TickInput, TickOutput};

/// Streams a running session to Rerun: the scene model once, then every tick through
/// [`LiveView::on_tick`] (per-tick data decimated to the view rate; plans and events always).
/// Logging never fails the session: refused calls are counted in the final stats.
pub struct LiveView {
    out: Out,
    logger: SessionLogger,
}

impl LiveView {
    /// Opens `sink` (usually [`Sink::Spawn`] or [`Sink::Connect`]) and logs the layout and
    /// the static scene model of `object`'s session.
    pub fn new(
        sink: &Sink,
        model: &EnvironmentModel,
        object: &str,
        opts: &ViewOptions,
    ) -> Result<Self, ViewerError> {
        opts.validate()?;
        let rec = open_stream(sink, &format!("{} (live)", model.scene.name))?;
        Self::from_stream(rec, model, object, opts)
    }

    /// Same on an existing stream.
    pub fn from_stream(
        rec: RecordingStream,
        model: &EnvironmentModel,
        object: &str,
        opts: &ViewOptions,
    ) -> Result<Self, ViewerError> {
        opts.validate()?;
        let ws = &model.scene.workspace;
        let layout = Layout {
            scenes: vec![SceneView {
                root: String::new(),
                name: model.scene.name.clone(),
                workspace: Some((
                    [ws.mins.x, ws.mins.y, ws.mins.z],
                    [ws.maxs.x, ws.maxs.y, ws.maxs.z],
                )),
            }],
            force_limit: opts.force_limit_n.unwrap_or(10.0),
            comparison: false,
        };
        crate::blueprint::send(&rec, &layout)?;
        let mut out = Out::live(rec);
        let mut logger = SessionLogger::new(Paths::lone(), opts);
        logger.stats.source = String::new();
        logger.log_model(&mut out, model, object);
        Ok(LiveView { out, logger })
    }

    /// Logs one tick (call it after the stack produced `out` for `input`).
    pub fn on_tick(&mut self, input: &TickInput, out: &TickOutput) {
        self.logger.log_tick(&mut self.out, Some(input), out);
    }

    /// The underlying stream.
    pub fn stream(&self) -> &RecordingStream {
        &self.out.rec
    }

    /// Flushes the stream and returns what was logged.
    pub fn finish(mut self) -> Result<ConversionStats, ViewerError> {
        self.logger.finish(&mut self.out);
        self.out.flush_series();
        self.out
            .rec
            .flush_with_timeout(std::time::Duration::from_secs(10))
            .map_err(|e| ViewerError::Flush(e.to_string()))?;
        Ok(ConversionStats {
            sessions: vec![self.logger.stats.clone()],
            entity_paths: std::mem::take(&mut self.out.paths),
            timelines: std::mem::take(&mut self.out.timelines),
            log_error_count: self.out.error_count,
            log_errors: std::mem::take(&mut self.out.errors),
            color_key: None,
        })
    }
}

impl TickSink for LiveView {
    fn on_tick(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
        _: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError> {
        LiveView::on_tick(self, input, out);
        Ok(ControlFlow::Continue(()))
    }
}
