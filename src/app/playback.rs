//! Playback of a trajectory as a pure state machine: which frame is shown, when the next one is due,
//! and what happens at the ends (loop, once, bounce). No GL, no window and no clock of its own in here:
//! every call that depends on time takes `now`, so the logic is unit-testable and reproducible.
//!
//! Every frame is shown, as VMD, PyMOL and OVITO play a trajectory: the rate is a ceiling, and when
//! decoding or drawing is slower than it, the next frame follows as soon as the last is on screen.
//! With [`Playback::set_skip_frames`] playback keeps time instead, as a video player does: a late
//! tick jumps over the frames whose time has passed. Frames are never queued. The window ticks only
//! once the frame wanted is on screen, so a reader slower than the rate sets the pace instead of
//! being overtaken by it.

use std::time::{Duration, Instant};

/// What playback does when it reaches the last (or, bouncing back, the first) frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlayMode {
    /// Start again from the first frame.
    #[default]
    Loop,
    /// Stop at the last frame.
    Once,
    /// Reverse direction at either end.
    Bounce,
}

impl PlayMode {
    /// All modes, in the order the panel lists them.
    pub fn all() -> [PlayMode; 3] {
        [PlayMode::Loop, PlayMode::Once, PlayMode::Bounce]
    }

    /// The word the panel shows.
    pub fn name(self) -> &'static str {
        match self {
            PlayMode::Loop => "loop",
            PlayMode::Once => "once",
            PlayMode::Bounce => "bounce",
        }
    }
}

/// Default playback rate, frames per second.
pub const DEFAULT_FPS: f64 = 10.0;

/// The slowest playback rate, frames per second (the panel's slider and `--fps` span the same).
pub const MIN_FPS: f64 = 0.1;

/// The fastest playback rate, frames per second.
pub const MAX_FPS: f64 = 1000.0;

/// The playback state: current frame, playing or paused, mode, rate and the time the next frame is due.
#[derive(Debug, Clone, PartialEq)]
pub struct Playback {
    frame_count: usize,
    current: usize,
    playing: bool,
    mode: PlayMode,
    fps: f64,
    forward: bool,
    stride: usize,
    skip_frames: bool,
    due: Option<Instant>,
    skipped: u64,
    /// Paused because the frames went (a followed file written again by a restarted job): plays
    /// on once there are frames to play again.
    paused_for_frames: bool,
    /// Playing once ended on the last frame (and nothing moved since): frames the file gains while
    /// it is followed play on from there.
    ended: bool,
}

/// One stride of `s` from frame `cur` of frames 0..=`last`, looping (`forward` or back): the frame it
/// lands on, and whether it went round an end (a stride past the last frame goes on at frame 0, one
/// back past frame 0 at the last).
fn loop_stride(cur: usize, s: usize, last: usize, forward: bool) -> (usize, bool) {
    match forward {
        true if cur + s > last => (0, true),
        true => (cur + s, false),
        false if cur < s => (last, true),
        false => (cur - s, false),
    }
}

/// The frames a stride moves among `frame_count` frames: the stride, or one to the last frame where
/// it is longer than the file (a stride kept from a longer file), at least 1.
pub fn stride_within(stride: usize, frame_count: usize) -> usize {
    stride.min(frame_count.saturating_sub(1)).max(1)
}

impl Playback {
    /// Paused at frame 0 of `frame_count` frames, looping at [`DEFAULT_FPS`], every frame shown.
    pub fn new(frame_count: usize) -> Self {
        Playback {
            frame_count,
            current: 0,
            playing: false,
            mode: PlayMode::Loop,
            fps: DEFAULT_FPS,
            forward: true,
            stride: 1,
            skip_frames: false,
            due: None,
            skipped: 0,
            paused_for_frames: false,
            ended: false,
        }
    }

    /// The frame to show.
    pub fn current(&self) -> usize {
        self.current
    }

    /// Number of frames in the trajectory.
    pub fn frame_count(&self) -> usize {
        self.frame_count
    }

    /// Whether frames advance with time.
    pub fn is_playing(&self) -> bool {
        self.playing
    }

    /// Whether playing, or waiting to play on once there are frames (a followed job that has
    /// written none yet, a file cut shorter): what the Play button toggles, and names.
    pub fn is_playing_or_waiting(&self) -> bool {
        self.playing || self.paused_for_frames
    }

    /// What happens at the ends.
    pub fn mode(&self) -> PlayMode {
        self.mode
    }

    /// Requested rate, frames per second.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// +1 while playing toward the last frame, −1 while bouncing back.
    pub fn direction(&self) -> isize {
        if self.forward { 1 } else { -1 }
    }

    /// Frames each tick (and each step) moves: 1 shows every frame, 10 every tenth (VMD's step).
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// The frames a tick moves in this file ([`stride_within`]).
    pub fn effective_stride(&self) -> usize {
        stride_within(self.stride, self.frame_count)
    }

    /// Move `stride` frames a tick and a step (at least 1).
    pub fn set_stride(&mut self, stride: usize) {
        self.stride = stride.max(1);
    }

    /// Whether a late tick jumps over the frames whose time has passed (keeping time), rather than
    /// showing the next frame.
    pub fn skips_frames(&self) -> bool {
        self.skip_frames
    }

    /// Keep time by skipping frames (`true`), or show every frame, as fast as they come but no
    /// faster than the rate (`false`, the default).
    pub fn set_skip_frames(&mut self, on: bool) {
        self.skip_frames = on;
    }

    /// Frames jumped over since the start because ticks came later than the rate asked for (only
    /// while [`Playback::skips_frames`]).
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// When the next frame is due; `None` while paused (nothing to wait for).
    pub fn next_due(&self) -> Option<Instant> {
        if self.playing { self.due } else { None }
    }

    fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.fps)
    }

    fn last_index(&self) -> usize {
        self.frame_count.saturating_sub(1)
    }

    /// Start playing; the next frame is due one period after `now`. Playing "once" from the last frame
    /// starts again at the first. A trajectory of one frame (or none) never plays.
    pub fn play(&mut self, now: Instant) {
        if self.frame_count < 2 {
            // nothing to play yet (a followed file whose frames are to come): once there is
            self.paused_for_frames = true;
            return;
        }
        if self.mode == PlayMode::Once && self.current == self.last_index() {
            self.current = 0;
        }
        self.playing = true;
        self.due = Some(now + self.period());
    }

    /// While playing, count the next frame's period from `now` (what came before was not playing
    /// time: the window opening and its first frame drawn), so that nothing is skipped for it.
    pub fn restart_clock(&mut self, now: Instant) {
        if self.playing {
            self.due = Some(now + self.period());
        }
    }

    /// Stop advancing.
    pub fn pause(&mut self) {
        self.playing = false;
        self.due = None;
        self.paused_for_frames = false;
        self.ended = false;
    }

    /// Play if paused, pause if playing.
    pub fn toggle(&mut self, now: Instant) {
        // waiting to play once there are frames counts as playing: the toggle stops the wait
        if self.is_playing_or_waiting() { self.pause() } else { self.play(now) }
    }

    /// Change what happens at the ends. Leaving bounce turns the direction forward again.
    pub fn set_mode(&mut self, mode: PlayMode) {
        self.mode = mode;
        if mode != PlayMode::Bounce {
            self.forward = true;
        }
    }

    /// Change the rate (clamped to [`MIN_FPS`]–[`MAX_FPS`]); a playing trajectory's next frame is
    /// rescheduled.
    pub fn set_fps(&mut self, fps: f64, now: Instant) {
        self.fps = if fps.is_finite() { fps.clamp(MIN_FPS, MAX_FPS) } else { DEFAULT_FPS };
        if self.playing {
            self.due = Some(now + self.period());
        }
    }

    /// Jump to frame `index` (clamped to the last frame). Playing continues from there.
    pub fn seek(&mut self, index: usize) {
        self.current = index.min(self.last_index());
        self.ended = false;
    }

    /// Move `delta` strides and pause, as a step key does. Looping, a stride past the last frame
    /// goes on at frame 0 and one back past frame 0 at the last, as a tick does (VMD's step in its
    /// loop style); once and bouncing, the ends stop it.
    pub fn step(&mut self, delta: isize) {
        self.pause();
        let last = self.last_index();
        if self.mode == PlayMode::Loop && last > 0 {
            let s = self.effective_stride();
            let mut cur = self.current;
            // stride by stride; once round an end the walk repeats every `last / s + 1` strides
            // (0, s, 2s, … forward; last, last − s, … back), so what is left is taken modulo that
            let mut left = delta.unsigned_abs();
            let mut wrapped = false;
            while left > 0 {
                let (next, wrap) = loop_stride(cur, s, last, delta > 0);
                cur = next;
                left -= 1;
                if wrap && !wrapped {
                    wrapped = true;
                    left %= last / s + 1;
                }
            }
            self.seek(cur);
            return;
        }
        let target = self.current.saturating_add_signed(delta.saturating_mul(self.stride as isize));
        self.seek(target);
    }

    /// Go to the first frame.
    pub fn first(&mut self) {
        self.seek(0);
    }

    /// Go to the last frame.
    pub fn last(&mut self) {
        self.seek(self.last_index());
    }

    /// The trajectory grew or shrank (follow mode): keep the current frame where it still exists.
    /// Fewer than two frames pause playback; where it was playing, it plays on once there are
    /// two again (unless paused meanwhile). Playing once that ended on the last frame plays on
    /// through the frames the file gained (unless moved or paused since).
    pub fn set_frame_count(&mut self, frame_count: usize) {
        let grew = frame_count > self.frame_count;
        self.frame_count = frame_count;
        if std::mem::take(&mut self.ended) && grew {
            // played once to what was the end: on through the frames that came
            self.playing = true;
            self.due = Some(Instant::now() + self.period());
        }
        self.current = self.current.min(self.last_index());
        if frame_count < 2 {
            let was = self.playing || self.paused_for_frames;
            self.pause();
            self.paused_for_frames = was;
        } else if std::mem::take(&mut self.paused_for_frames) {
            // the frames are back: on from where it is, as it played before they went
            self.playing = true;
            self.due = Some(Instant::now() + self.period());
        }
    }

    /// Advance by the frames due at `now`; returns whether the current frame changed. Showing every
    /// frame, a tick moves one frame, and the next is due a period after this one was, or a period
    /// from now if that has passed too: a late frame delays the ones after it instead of being made
    /// up for by a burst. Skipping frames, a tick that comes n periods late moves n frames at once (n − 1 of them skipped).
    pub fn tick(&mut self, now: Instant) -> bool {
        let Some(due) = self.due.filter(|_| self.playing) else {
            return false;
        };
        if now < due {
            return false;
        }
        let period = self.period();
        let late = now.duration_since(due).as_secs_f64();
        let periods = if self.skip_frames { 1 + (late / period.as_secs_f64()).floor() as u64 } else { 1 };
        let next = due + period.mul_f64(periods as f64);
        self.due = Some(if next > now { next } else { now + period });
        // A tick later than a whole second is a stall (a window dragged, a laptop asleep): restart
        // the clock rather than racing to catch up.
        if late > 1.0 {
            self.due = Some(now + period);
        }
        let before = self.current;
        let moved = self.advance(periods);
        self.skipped += moved.saturating_sub(1);
        self.current != before
    }

    /// Move `n` strides under the current mode; returns how many were moved (fewer where "once"
    /// reaches the last frame). A stride past the end: looping, the next is frame 0 (not the last);
    /// once, the last frame is shown and playback stops; bouncing, the end is shown and the
    /// direction turns. `n` is at most about a second of periods (a later tick restarts the clock).
    fn advance(&mut self, n: u64) -> u64 {
        let last = self.last_index();
        if last == 0 {
            self.pause();
            return 0;
        }
        // a stride past the last frame is one to it (looping, it would never leave frame 0)
        let s = self.effective_stride();
        let mut moved = 0;
        while moved < n {
            let cur = self.current;
            moved += 1;
            match self.mode {
                PlayMode::Loop => self.current = loop_stride(cur, s, last, true).0,
                PlayMode::Once => {
                    self.current = (cur + s).min(last);
                    if self.current == last {
                        self.pause();
                        self.ended = true;
                        break;
                    }
                }
                PlayMode::Bounce => {
                    // at an end already (playing started there): turn first
                    if cur == last {
                        self.forward = false;
                    } else if cur == 0 {
                        self.forward = true;
                    }
                    self.current = if self.forward { (cur + s).min(last) } else { cur.saturating_sub(s) };
                    // and turn on reaching one, so that the reader reads ahead the way back
                    if self.current == last {
                        self.forward = false;
                    } else if self.current == 0 {
                        self.forward = true;
                    }
                }
            }
        }
        moved
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t0: Instant, secs: f64) -> Instant {
        t0 + Duration::from_secs_f64(secs)
    }

    /// A followed file written again from its start has no frame for a while: playing pauses,
    /// and plays on once frames are back, where the user did not pause it meanwhile.
    #[test]
    fn playing_pauses_while_the_frames_are_gone_and_plays_on_when_they_are_back() {
        let t0 = Instant::now();
        let mut p = Playback::new(10);
        p.play(t0);
        p.set_frame_count(0);
        assert!(!p.is_playing());
        p.set_frame_count(1);
        assert!(!p.is_playing(), "one frame is nothing to play");
        p.set_frame_count(3);
        assert!(p.is_playing(), "plays on with frames back");
        // paused by the user while the frames were gone: stays paused
        p.set_frame_count(0);
        p.pause();
        p.set_frame_count(5);
        assert!(!p.is_playing());
        // never playing: stays paused
        let mut q = Playback::new(10);
        q.set_frame_count(0);
        q.set_frame_count(10);
        assert!(!q.is_playing());
        // asked to play before there were frames (`--play --follow` on a job just begun): plays
        // once there are
        let mut r = Playback::new(0);
        r.play(t0);
        assert!(!r.is_playing());
        r.set_frame_count(4);
        assert!(r.is_playing());
        // and the toggle (Space) while it waits calls the wait off
        let mut u = Playback::new(1);
        u.toggle(t0);
        u.toggle(t0);
        u.set_frame_count(4);
        assert!(!u.is_playing());
    }

    #[test]
    fn a_clock_restarted_skips_nothing_for_the_time_before() {
        let t0 = Instant::now();
        let mut p = Playback::new(10);
        p.set_fps(10.0, t0);
        p.play(t0);
        // the window took 0.75 s to show its first frame: 7 periods that were not playing time
        p.restart_clock(at(t0, 0.75));
        assert!(!p.tick(at(t0, 0.8)), "not due before a period from the restart");
        assert!(p.tick(at(t0, 0.851)));
        assert_eq!((p.current(), p.skipped()), (1, 0));
        // without the restart the first tick moves 8 frames, 7 skipped
        let mut q = Playback::new(10);
        q.set_skip_frames(true);
        q.set_fps(10.0, t0);
        q.play(t0);
        q.tick(at(t0, 0.851));
        assert_eq!((q.current(), q.skipped()), (8, 7));
        // paused, it does nothing
        q.pause();
        q.restart_clock(at(t0, 2.0));
        assert_eq!(q.next_due(), None);
    }

    #[test]
    fn loop_wraps_to_the_first_frame() {
        let t0 = Instant::now();
        let mut p = Playback::new(3);
        p.set_fps(10.0, t0);
        p.play(t0);
        let frames: Vec<usize> = (1..=4)
            .map(|i| {
                p.tick(at(t0, 0.1 * f64::from(i) + 0.001));
                p.current()
            })
            .collect();
        assert_eq!(frames, vec![1, 2, 0, 1]);
        assert!(p.is_playing());
    }

    #[test]
    fn once_stops_at_the_last_frame_and_replays_from_the_first() {
        let t0 = Instant::now();
        let mut p = Playback::new(3);
        p.set_mode(PlayMode::Once);
        p.play(t0);
        for i in 1..=5 {
            p.tick(at(t0, 0.1 * f64::from(i) + 0.001));
        }
        assert_eq!(p.current(), 2);
        assert!(!p.is_playing());
        assert_eq!(p.next_due(), None, "nothing is due once stopped");
        p.play(at(t0, 1.0));
        assert_eq!(p.current(), 0);
    }

    #[test]
    fn bounce_reverses_at_both_ends() {
        let t0 = Instant::now();
        let mut p = Playback::new(3);
        p.set_mode(PlayMode::Bounce);
        p.play(t0);
        let frames: Vec<usize> = (1..=6)
            .map(|i| {
                p.tick(at(t0, 0.1 * f64::from(i) + 0.001));
                p.current()
            })
            .collect();
        assert_eq!(frames, vec![1, 2, 1, 0, 1, 2]);
    }

    #[test]
    fn late_ticks_skip_frames_instead_of_queueing_them() {
        let t0 = Instant::now();
        let mut p = Playback::new(100);
        p.set_skip_frames(true);
        p.play(t0);
        assert!(!p.tick(at(t0, 0.05)), "nothing is due before one period");
        assert!(p.tick(at(t0, 0.55)));
        assert_eq!(p.current(), 5);
        assert_eq!(p.skipped(), 4);
        let due = p.next_due().unwrap();
        assert!(due > at(t0, 0.55) && due <= at(t0, 0.6 + 1e-6));
    }

    #[test]
    fn every_frame_is_shown_when_ticks_come_late_and_no_burst_follows() {
        let t0 = Instant::now();
        let mut p = Playback::new(100);
        assert!(!p.skips_frames(), "every frame by default, as VMD, PyMOL and OVITO play");
        p.play(t0);
        // drawing takes 0.35 s a frame at 10 fps: one frame a tick, nothing skipped
        let shown: Vec<usize> = (1..=4)
            .map(|i| {
                assert!(p.tick(at(t0, 0.35 * f64::from(i))));
                p.current()
            })
            .collect();
        assert_eq!(shown, vec![1, 2, 3, 4]);
        assert_eq!(p.skipped(), 0);
        // drawing fast again, the rate is the ceiling: a period after the last frame changed, and
        // no burst to make up for the late ones
        assert_eq!(p.next_due(), Some(at(t0, 1.5)));
        assert!(!p.tick(at(t0, 1.45)));
        assert!(p.tick(at(t0, 1.501)));
        assert!(!p.tick(at(t0, 1.59)));
        assert!(p.tick(at(t0, 1.601)));
        assert_eq!((p.current(), p.skipped()), (6, 0));
    }

    /// Playing once to the end of a followed file waits there: the frames it gains play on from
    /// where it ended; paused or moved meanwhile, it stays.
    #[test]
    fn playing_once_to_the_end_of_a_growing_file_plays_on() {
        let t0 = Instant::now();
        let mut p = Playback::new(3);
        p.set_mode(PlayMode::Once);
        p.play(t0);
        for k in 1..4 {
            p.tick(t0 + p.period() * k);
        }
        assert_eq!((p.current(), p.is_playing()), (2, false), "ended on the last frame");
        p.set_frame_count(5);
        assert!(p.is_playing(), "the frames that came do not play");
        assert_eq!(p.current(), 2, "it starts again from the first instead of playing on");
        // moved by hand after the end: the file's new frames wait for Play
        let mut q = Playback::new(3);
        q.set_mode(PlayMode::Once);
        q.play(t0);
        for k in 1..4 {
            q.tick(t0 + q.period() * k);
        }
        q.step(-1);
        q.set_frame_count(5);
        assert!(!q.is_playing());
    }

    /// A stride kept from a longer file moves one to the last frame here, and is what the reader
    /// reads ahead by: a stride of 50 over 10 frames moves 9, over 1 frame 1.
    #[test]
    fn a_stride_longer_than_the_file_moves_to_its_last_frame() {
        let mut p = Playback::new(10);
        p.set_stride(50);
        assert_eq!((p.stride(), p.effective_stride()), (50, 9));
        p.set_frame_count(1);
        assert_eq!((p.stride(), p.effective_stride()), (50, 1));
    }

    /// A stride of 3 shows every third frame, as VMD's step does: looping it starts again at
    /// frame 0, once it ends on the last frame whether a stride lands there or not, bouncing it
    /// turns at either end; a late tick moves whole strides, and the step keys move one.
    #[test]
    fn a_stride_moves_that_many_frames_and_stops_at_the_ends() {
        let t0 = Instant::now();
        let played = |frames: usize, mode: PlayMode, stride: usize, ticks: u32| {
            let mut p = Playback::new(frames);
            p.set_mode(mode);
            p.set_stride(stride);
            p.play(t0);
            let mut shown = vec![p.current()];
            for i in 1..=ticks {
                p.tick(at(t0, 0.1 * f64::from(i) + 0.001));
                shown.push(p.current());
            }
            (shown, p.is_playing())
        };
        assert_eq!(played(10, PlayMode::Loop, 3, 6), (vec![0, 3, 6, 9, 0, 3, 6], true));
        assert_eq!(played(10, PlayMode::Once, 3, 4), (vec![0, 3, 6, 9, 9], false));
        assert_eq!(played(11, PlayMode::Once, 3, 5), (vec![0, 3, 6, 9, 10, 10], false));
        assert_eq!(played(10, PlayMode::Bounce, 4, 7), (vec![0, 4, 8, 9, 5, 1, 0, 4], true));
        // a tick three periods late, skipping frames: three strides at once, two skipped
        let mut p = Playback::new(100);
        p.set_stride(5);
        p.set_skip_frames(true);
        p.play(t0);
        assert!(p.tick(at(t0, 0.301)));
        assert_eq!((p.current(), p.skipped()), (15, 2));
        // the step keys move a stride; looping, past an end they go on at the other, as a tick
        // does (VMD's step in its loop style)
        p.step(1);
        assert_eq!(p.current(), 20);
        p.step(-4);
        assert_eq!(p.current(), 0);
        p.step(-1);
        assert_eq!(p.current(), 99);
        p.step(1);
        assert_eq!(p.current(), 0);
        p.seek(97);
        p.step(1);
        assert_eq!(p.current(), 0, "97 + 5 is past the end: frame 0, as a tick goes");
        // once and bouncing, the ends stop them
        for mode in [PlayMode::Once, PlayMode::Bounce] {
            p.set_mode(mode);
            p.seek(2);
            p.step(-1);
            assert_eq!(p.current(), 0, "{mode:?}");
            p.seek(97);
            p.step(1);
            assert_eq!(p.current(), 99, "{mode:?}");
        }
        // many strides at once land where as many single steps do (the walk repeats, so a
        // stride count of any size takes no longer than a turn of the loop)
        p.set_mode(PlayMode::Loop);
        p.set_stride(7);
        for (start, delta) in [(3, 40), (95, 999), (50, -333), (0, -1)] {
            p.seek(start);
            p.step(delta);
            let at = p.current();
            p.seek(start);
            for _ in 0..delta.unsigned_abs() {
                p.step(delta.signum());
            }
            assert_eq!(at, p.current(), "{start} by {delta}");
        }
        for delta in [isize::MAX, isize::MIN] {
            p.step(delta);
            assert!(p.current() < 100);
        }
        // a stride longer than the file steps from end to end
        p.set_mode(PlayMode::Loop);
        p.set_stride(1000);
        p.first();
        p.step(1);
        assert_eq!(p.current(), 99);
        p.step(1);
        assert_eq!(p.current(), 0);
        p.set_stride(0);
        assert_eq!(p.stride(), 1);
        // a stride of the whole trajectory or more goes from end to end (not 0 to 0 for ever)
        for stride in [10, 1000] {
            assert_eq!(played(10, PlayMode::Loop, stride, 4), (vec![0, 9, 0, 9, 0], true), "stride {stride}");
        }
    }

    #[test]
    fn step_and_seek_clamp_and_pause() {
        let t0 = Instant::now();
        let mut p = Playback::new(10);
        p.set_mode(PlayMode::Once);
        p.play(t0);
        p.step(-3);
        assert_eq!(p.current(), 0);
        assert!(!p.is_playing());
        p.step(4);
        assert_eq!(p.current(), 4);
        p.seek(99);
        assert_eq!(p.current(), 9);
        p.first();
        assert_eq!(p.current(), 0);
        p.last();
        assert_eq!(p.current(), 9);
        p.set_frame_count(5);
        assert_eq!(p.current(), 4);
    }

    #[test]
    fn a_single_frame_never_plays() {
        let mut p = Playback::new(1);
        p.play(Instant::now());
        assert!(!p.is_playing());
        assert_eq!(p.next_due(), None);
    }

    /// Waiting to play on once there are frames is what the Play button names "Pause" and stops:
    /// it read "Play" while a followed job had written no frame, and a click on it stopped the
    /// wait without a word.
    #[test]
    fn waiting_for_frames_is_playing_for_the_button() {
        let now = Instant::now();
        let mut p = Playback::new(0);
        p.play(now);
        assert!(!p.is_playing() && p.is_playing_or_waiting());
        p.toggle(now);
        assert!(!p.is_playing_or_waiting(), "the toggle stops the wait");
        p.set_frame_count(8);
        assert!(!p.is_playing(), "stopped, it does not start when the frames come");
        let mut p = Playback::new(0);
        p.play(now);
        p.set_frame_count(8);
        assert!(p.is_playing() && p.is_playing_or_waiting(), "waiting, it plays when they come");
    }
}
