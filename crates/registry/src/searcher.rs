//! Running absolute searches beside the real-time path: a rayon pool of its own (so the
//! tracker thread keeps its core), at most one search in flight, and a newer request
//! replacing one still waiting (a stale frame is not worth searching). Asking never
//! blocks on a search; results come back through a channel, each with the frame it
//! searched, and a replaced request's frame comes back at once: the caller reuses them
//! instead of allocating a frame per request.

use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use groundtrack_tracker::ImagePose;
use rayon::{ThreadPool, ThreadPoolBuilder};

use crate::experience::{Candidate, ExperienceMode, MAX_CANDIDATES, Source, taught_alone};
use crate::geometry::PATCH_PIXELS;
use crate::half::HalfImage;
use crate::search::{Query, SearchConfig, SearchResult, Verdict, aligned_patch, search_among};
use groundtrack_tracker::kernels::active_kernel;

/// One search to run: the frame (half resolution, already corrected), what to look for
/// in it (a registered image as taught first, then its experiences, all at its pose:
/// searched at once, each quadrant from the look that matches it best) and the estimate
/// when the frame was taken.
#[derive(Clone, Debug)]
pub struct SearchRequest {
    /// Sequence number of the frame searched.
    pub frame_seq: u64,
    /// Which registered image.
    pub image_index: usize,
    /// What to look for: the image as taught, then its experiences; `None`s after.
    pub candidates: [Option<Candidate>; MAX_CANDIDATES],
    /// The estimate when the frame was taken (P_SEARCH).
    pub estimate: ImagePose,
    /// The frame.
    pub frame: HalfImage,
}

impl SearchRequest {
    /// A request for the registered image `image_index` as taught alone.
    pub fn taught(
        frame_seq: u64,
        image_index: usize,
        reference: [u8; PATCH_PIXELS],
        registered: ImagePose,
        estimate: ImagePose,
        frame: HalfImage,
    ) -> SearchRequest {
        let candidates = taught_alone(Candidate {
            reference,
            pose: registered,
            source: Source::Taught,
        });
        SearchRequest {
            frame_seq,
            image_index,
            candidates,
            estimate,
            frame,
        }
    }
}

/// A finished search.
#[derive(Clone, Debug)]
pub struct SearchOutcome {
    /// Sequence number of the frame searched.
    pub frame_seq: u64,
    /// Which registered image.
    pub image_index: usize,
    /// The estimate when the frame was taken (P_SEARCH), for eq. 5.
    pub estimate: ImagePose,
    /// The result, or why the search could not run.
    pub result: Result<SearchResult, String>,
    /// The newest look a quadrant of the result was taken from (`search_among`).
    pub source: Source,
    /// How many looks were searched at once (the image as taught and its experiences).
    pub looks: usize,
    /// Accepted and learning: the registered image's pixels as the searched frame shows
    /// them where it was found (to keep as an experience); else zeros.
    pub seen: [u8; PATCH_PIXELS],
    /// How long it took, all its looks, milliseconds.
    pub ms: f64,
    /// The frame searched, handed back for reuse (`None` once taken).
    pub frame: Option<HalfImage>,
}

#[derive(Debug, Default)]
struct Slot {
    waiting: Option<SearchRequest>,
    running: bool,
    superseded: u64,
}

/// The absolute-search service.
pub struct Searcher {
    pool: Arc<ThreadPool>,
    slot: Arc<Mutex<Slot>>,
    config: SearchConfig,
    done_tx: Sender<SearchOutcome>,
    done_rx: Receiver<SearchOutcome>,
}

impl Searcher {
    /// A searcher with its own pool of `threads` named `abs-search-N`.
    pub fn new(
        config: SearchConfig,
        threads: usize,
    ) -> Result<Searcher, rayon::ThreadPoolBuildError> {
        Searcher::with_thread_start(config, threads, |_| {})
    }

    /// A searcher whose threads each call `start` (with their index) first: to lower
    /// their priority, say.
    pub fn with_thread_start(
        config: SearchConfig,
        threads: usize,
        start: impl Fn(usize) + Send + Sync + 'static,
    ) -> Result<Searcher, rayon::ThreadPoolBuildError> {
        let pool = ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(|i| format!("abs-search-{i}"))
            .start_handler(start)
            .build()?;
        let (done_tx, done_rx) = mpsc::channel();
        Ok(Searcher {
            pool: Arc::new(pool),
            slot: Arc::default(),
            config,
            done_tx,
            done_rx,
        })
    }

    /// Asks for a search; returns at once. A request still waiting is replaced, and its
    /// frame given back.
    pub fn request(&self, request: SearchRequest) -> Option<HalfImage> {
        let mut slot = self.slot.lock().unwrap_or_else(PoisonError::into_inner);
        let replaced = slot.waiting.replace(request).map(|r| r.frame);
        if replaced.is_some() {
            slot.superseded += 1;
        }
        if slot.running {
            return replaced;
        }
        slot.running = true;
        drop(slot);
        let (slot, pool, config, done) = (
            Arc::clone(&self.slot),
            Arc::clone(&self.pool),
            self.config.clone(),
            self.done_tx.clone(),
        );
        self.pool.spawn(move || run(&slot, &pool, &config, &done));
        replaced
    }

    /// A finished search, if one is ready; never waits.
    pub fn try_result(&self) -> Option<SearchOutcome> {
        self.done_rx.try_recv().ok()
    }

    /// Waits for the next finished search (tests, and lock-step simulation).
    pub fn wait_result(&self) -> Option<SearchOutcome> {
        self.done_rx.recv().ok()
    }

    /// Whether a search is running or waiting.
    pub fn busy(&self) -> bool {
        let slot = self.slot.lock().unwrap_or_else(PoisonError::into_inner);
        slot.running || slot.waiting.is_some()
    }

    /// Requests replaced by a newer one before they ran.
    pub fn superseded(&self) -> u64 {
        self.slot
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .superseded
    }
}

/// The worker: searches whatever waits until nothing does.
fn run(slot: &Mutex<Slot>, pool: &ThreadPool, config: &SearchConfig, done: &Sender<SearchOutcome>) {
    loop {
        let request = {
            let mut slot = slot.lock().unwrap_or_else(PoisonError::into_inner);
            match slot.waiting.take() {
                Some(r) => r,
                None => {
                    slot.running = false;
                    return;
                }
            }
        };
        let started = Instant::now();
        let looks: Vec<&Candidate> = request.candidates.iter().flatten().collect();
        let (result, source, seen) = match looks.is_empty() {
            false => search_looks(pool, config, &request, &looks),
            true => (
                Err("nothing to search for".to_string()),
                Source::Taught,
                [0; PATCH_PIXELS],
            ),
        };
        let outcome = SearchOutcome {
            frame_seq: request.frame_seq,
            image_index: request.image_index,
            estimate: request.estimate,
            result,
            source,
            looks: looks.len(),
            seen,
            ms: started.elapsed().as_secs_f64() * 1000.0,
            frame: Some(request.frame),
        };
        // The receiver is gone only when the searcher is dropped: nothing to tell.
        let _ = done.send(outcome);
    }
}

/// One search of `looks` (the image as taught, then its experiences; at least one) in
/// `request`'s frame: the result, the newest look a quadrant was taken from, and
/// (accepted) the ground at the image's pose as the frame shows it.
fn search_looks(
    pool: &ThreadPool,
    config: &SearchConfig,
    request: &SearchRequest,
    looks: &[&Candidate],
) -> (Result<SearchResult, String>, Source, [u8; PATCH_PIXELS]) {
    let (taught, others) = (looks[0], &looks[1..]);
    let query = Query {
        reference: &taught.reference,
        registered: taught.pose,
        estimate: request.estimate,
    };
    let other_pixels: Vec<&[u8; PATCH_PIXELS]> = others.iter().map(|c| &c.reference).collect();
    let found = pool.install(|| {
        search_among(
            active_kernel(),
            &request.frame,
            &query,
            &other_pixels,
            config,
        )
    });
    match found {
        Ok((result, chosen)) => {
            let source = (chosen.iter().map(|&c| looks[c].source))
                .max_by_key(|s| match s {
                    Source::Taught => 0,
                    Source::Experience { session } => u64::from(*session) + 1,
                })
                .unwrap_or(Source::Taught);
            // Only a repeat that learns keeps what was found.
            let seen = match (config.experiences, result.verdict, &result.offset) {
                (ExperienceMode::Learn, Verdict::Accepted, Some(offset)) => {
                    aligned_patch(&request.frame, &query, offset)
                }
                _ => [0; PATCH_PIXELS],
            };
            (Ok(result), source, seen)
        }
        Err(e) => (Err(e.to_string()), Source::Taught, [0; PATCH_PIXELS]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Geometry;
    use groundtrack_tracker::GrayImage;

    #[test]
    fn one_search_at_a_time_and_the_newest_request_is_never_dropped() {
        let geometry = Geometry::new(512, 480).unwrap();
        // Blocks of 4 × 4 random levels: texture at the half resolution's scale.
        let mut state = 12345u32;
        let blocks: Vec<u8> = (0..128 * 120)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 24) as u8
            })
            .collect();
        let data: Vec<u8> = (0..512 * 480)
            .map(|i| blocks[(i / 512 / 4) * 128 + (i % 512) / 4])
            .collect();
        let mut frame = HalfImage::new(geometry);
        frame
            .load(&GrayImage::new(512, 480, 512, &data).unwrap())
            .unwrap();
        let searcher = Searcher::new(SearchConfig::default(), 2).unwrap();
        let requests = 6u64;
        let mut handed_back = 0;
        for seq in 0..requests {
            let replaced = searcher.request(SearchRequest::taught(
                seq,
                seq as usize,
                frame.patch(),
                ImagePose::default(),
                ImagePose::default(),
                frame.clone(),
            ));
            handed_back += u64::from(replaced.is_some());
        }
        let mut seen = Vec::new();
        // Every request has been made: those not replaced each give one result.
        while seen.len() as u64 + searcher.superseded() < requests {
            let outcome = searcher.wait_result().unwrap();
            let result = outcome.result.unwrap();
            assert_eq!(result.verdict, Verdict::Accepted);
            assert!(result.offset.unwrap().t_px.length() < 0.1, "{result:?}");
            assert!(outcome.frame.is_some());
            seen.push(outcome.frame_seq);
        }
        // Each request either ran or was replaced by a newer one while it waited; the
        // last one ran; results come in the order asked.
        assert_eq!(seen.len() as u64 + searcher.superseded(), requests);
        assert_eq!(handed_back, searcher.superseded());
        assert_eq!(seen.last(), Some(&(requests - 1)));
        assert!(seen.windows(2).all(|w| w[0] < w[1]), "{seen:?}");
        assert!(
            searcher.superseded() >= 1,
            "six requests at once, yet none waited"
        );
        assert!(searcher.try_result().is_none());
    }
}
