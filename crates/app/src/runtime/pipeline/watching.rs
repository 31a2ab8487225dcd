//! The real-time thread's side of a [`Watch`]: every few frames it copies the frame, its
//! record, the reference pixels, the path's new poses and the latest search into a
//! snapshot buffer the watcher handed back, and publishes it without waiting. Frames an
//! absolute search is asked for on are kept (a copy each, at most a few), so the search
//! can be shown beside the frame it searched once its result comes in.

use std::num::NonZeroU32;

use groundtrack_control::Mode;
use groundtrack_registry::{SearchResult, Source};
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::Frame;

use groundtrack_localize::Localizer;

use super::drive::LiveCounts;
use crate::record::FrameRecord;
use crate::runtime::watch::{JobKind, SearchView, Watch, copy_frame, copy_patch};

/// Frames searched and kept until their search comes in: one running, one waiting, one
/// just asked for.
const KEPT: usize = 3;

/// One job's watch.
pub struct Watching {
    watch: Watch,
    job_number: u64,
    job: JobKind,
    mm_per_px: f64,
    /// Path poses published so far in this job.
    poses_sent: usize,
    /// The frames searched lately, by sequence number; `next` is overwritten next.
    searched: [Frame; KEPT],
    next: usize,
    /// The latest search, when there has been one.
    search: Option<SearchView>,
    /// The mode of the frame before: a frame that changes it is always offered.
    mode: Option<Mode>,
}

impl Watching {
    /// The watch of a job on a `width` × `height` camera of `mm_per_px`.
    pub fn new(watch: Watch, job: JobKind, width: u32, height: u32, mm_per_px: f64) -> Watching {
        let job_number = watch.next_job();
        Watching {
            watch,
            job_number,
            job,
            mm_per_px,
            poses_sent: 0,
            searched: std::array::from_fn(|_| Frame::new(width, height)),
            next: 0,
            search: None,
            mode: None,
        }
    }

    /// An absolute search was asked for on `frame`: keep it.
    pub fn searching(&mut self, frame: &Frame) {
        copy_frame(&mut self.searched[self.next], frame);
        self.next = (self.next + 1) % KEPT;
    }

    /// A search came in: its view for the snapshots to come.
    pub fn searched(
        &mut self,
        record: &FrameRecord,
        result: Option<SearchResult>,
        localizer: &Localizer,
    ) {
        let Some(s) = record.search else { return };
        let Some(frame) = self.searched.iter().find(|f| f.seq == s.searched_seq) else {
            return;
        };
        let path = localizer.path();
        if s.image_index >= path.len() {
            return;
        }
        let view = self.search.get_or_insert_with(|| SearchView {
            record: s,
            result,
            registered: Vec::new(),
            registered_pose: ImagePose::default(),
            searched: Frame::new(frame.width, frame.height),
        });
        view.record = s;
        view.result = result;
        let experience = match s.source {
            Source::Taught => None,
            Source::Experience { session } => {
                (path.experiences().of(s.image_index)).find(|e| e.session == session)
            }
        };
        let (pixels, pose) = match experience {
            Some(e) => (&e.pixels, e.pose),
            None => (path.pixels(s.image_index), path.poses()[s.image_index]),
        };
        copy_patch(&mut view.registered, pixels);
        view.registered_pose = pose;
        copy_frame(&mut view.searched, frame);
    }

    /// Every `every`th frame and each frame that changes the mode (the last of a job
    /// among them): a snapshot for the watcher, if it has a buffer free.
    pub fn offer(
        &mut self,
        record: &FrameRecord,
        frame: &Frame,
        localizer: &Localizer,
        legs: NonZeroU32,
        live: &LiveCounts,
    ) {
        let changed = self.mode.replace(record.mode) != Some(record.mode);
        if !changed && !frame.seq.is_multiple_of(self.watch.every) {
            return;
        }
        let Some(mut s) = self.watch.buffer() else {
            return;
        };
        s.job_number = self.job_number;
        s.job = self.job;
        s.legs = legs.get();
        s.mm_per_px = self.mm_per_px;
        copy_frame(&mut s.frame, frame);
        s.record = *record;
        for (group, out) in s.reference.iter_mut().enumerate() {
            localizer.tracker().reference_positions_into(group, out);
        }
        let poses = localizer.path().poses();
        let from = self.poses_sent.min(poses.len());
        s.path_from = from;
        s.path_poses.clear();
        s.path_poses.extend_from_slice(&poses[from..]);
        match (&self.search, &mut s.search) {
            (None, slot) => *slot = None,
            // This buffer shows this search already (the buffers go round): nothing to copy.
            (Some(view), Some(slot)) if slot.record == view.record => {}
            (Some(view), Some(slot)) => {
                slot.record = view.record;
                slot.result = view.result;
                slot.registered.clone_from(&view.registered);
                slot.registered_pose = view.registered_pose;
                copy_frame(&mut slot.searched, &view.searched);
            }
            // The buffer's first search: its room is made once.
            (Some(view), slot) => *slot = Some(view.clone()),
        }
        s.latency_ms = live.last_latency_ms();
        s.late = live.late();
        s.dropped = live.dropped();
        if self.watch.publish(s) {
            self.poses_sent = poses.len();
        }
    }
}
