//! Servo pulses, both ways: the outputs as the pulse widths the servos and the ESC take
//! (1500 µs neutral, 5 µs a servo unit, so ±100 is 1000–2000 µs, every 20 ms), and the RC
//! receiver's pulses measured from their edges back into servo units — with the receiver's
//! silence (no valid pulse for [`RC_TIMEOUT_US`]) as "no signal". The firmware's pins feed
//! these; the arithmetic is tested here.

use crate::wire::Outputs;

/// The neutral pulse, µs.
pub const NEUTRAL_US: u16 = 1500;

/// Microseconds a servo unit.
pub const US_PER_UNIT: u16 = 5;

/// The servo frame: a pulse every 20 ms (50 Hz).
pub const PERIOD_US: u16 = 20_000;

/// A pulse outside this range is not an RC channel (noise, a receiver in failsafe).
pub const VALID_US: core::ops::RangeInclusive<u32> = 900..=2100;

/// No valid pulse on a channel for this long and the RC signal counts as lost.
pub const RC_TIMEOUT_US: u32 = 100_000;

/// The pulse width for `units` (clamped to ±100).
pub fn pulse_us(units: i8) -> u16 {
    let units = i16::from(units).clamp(-100, 100);
    (NEUTRAL_US as i16 + units * US_PER_UNIT as i16) as u16
}

/// The pulse widths of the three outputs: front, rear, throttle.
pub fn pulses_us(o: Outputs) -> [u16; 3] {
    [o.steer_front, o.steer_rear, o.throttle].map(pulse_us)
}

/// The servo units of a pulse `us` wide, rounded and clamped to ±100; `None` outside
/// [`VALID_US`].
pub fn units_of_pulse(us: u32) -> Option<i8> {
    if !VALID_US.contains(&us) {
        return None;
    }
    let off = us as i32 - i32::from(NEUTRAL_US);
    let step = i32::from(US_PER_UNIT);
    // Rounded half away from zero.
    let units = (off + off.signum() * step / 2) / step;
    Some(units.clamp(-100, 100) as i8)
}

/// One RC channel's pulses, from the levels of its pin and the time each was seen.
#[derive(Clone, Copy, Debug, Default)]
pub struct PulseMeter {
    high: bool,
    /// When the pin last went high.
    rose_us: Option<u32>,
    /// The last valid pulse and when it ended.
    last: Option<(i8, u32)>,
}

impl PulseMeter {
    /// The pin reads `high` at `now_us` (wrapping microseconds); call it on every change,
    /// or as often as the pin is read.
    pub fn sample(&mut self, high: bool, now_us: u32) {
        if high == self.high {
            return;
        }
        self.high = high;
        if high {
            self.rose_us = Some(now_us);
        } else if let Some(rose) = self.rose_us.take()
            && let Some(units) = units_of_pulse(now_us.wrapping_sub(rose))
        {
            self.last = Some((units, now_us));
        }
    }

    /// The channel in servo units, `None` when no valid pulse ended in the last
    /// [`RC_TIMEOUT_US`].
    pub fn units(&self, now_us: u32) -> Option<i8> {
        self.last
            .filter(|&(_, at)| now_us.wrapping_sub(at) <= RC_TIMEOUT_US)
            .map(|(units, _)| units)
    }
}

/// The receiver's three channels (front, rear, throttle), all valid or none: a receiver
/// that has lost its transmitter stops pulsing or sends a failsafe outside the range.
pub fn rc_channels(meters: &[PulseMeter; 3], now_us: u32) -> Option<Outputs> {
    let [f, r, t] = meters.map(|m| m.units(now_us));
    Some(Outputs {
        steer_front: f?,
        steer_rear: r?,
        throttle: t?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_and_pulses_map_both_ways() {
        assert_eq!(pulse_us(0), 1500);
        assert_eq!(pulse_us(100), 2000);
        assert_eq!(pulse_us(-100), 1000);
        assert_eq!(pulse_us(i8::MIN), 1000);
        for u in -100..=100i8 {
            assert_eq!(units_of_pulse(u32::from(pulse_us(u))), Some(u));
        }
        assert_eq!(units_of_pulse(1502), Some(0));
        assert_eq!(units_of_pulse(1503), Some(1));
        assert_eq!(units_of_pulse(1497), Some(-1));
        assert_eq!(units_of_pulse(2100), Some(100));
        assert_eq!(units_of_pulse(899), None);
        assert_eq!(units_of_pulse(2101), None);
        assert_eq!(
            pulses_us(Outputs {
                steer_front: -37,
                steer_rear: 37,
                throttle: 26
            }),
            [1315, 1685, 1630]
        );
    }

    #[test]
    fn a_meter_reads_pulses_and_times_out() {
        let mut m = PulseMeter::default();
        assert_eq!(m.units(0), None);
        // 1630 µs pulses every 20 ms, sampled every 10 µs, across the timer's wrap.
        let start = u32::MAX - 30_000;
        for frame in 0..5u32 {
            let t0 = start.wrapping_add(frame * 20_000);
            for k in 0..2000u32 {
                let t = t0.wrapping_add(k * 10);
                m.sample(k * 10 < 1630, t);
            }
        }
        let end = start.wrapping_add(5 * 20_000);
        assert_eq!(m.units(end), Some(26));
        // A pulse outside the range is not taken; the last good one stays until the
        // timeout.
        m.sample(true, end);
        m.sample(false, end.wrapping_add(3000));
        assert_eq!(m.units(end.wrapping_add(3000)), Some(26));
        assert_eq!(m.units(end.wrapping_add(90_000)), None);
    }

    #[test]
    fn the_channels_count_only_together() {
        let mut meters = [PulseMeter::default(); 3];
        for (i, m) in meters.iter_mut().enumerate() {
            m.sample(true, 0);
            m.sample(false, 1500 + 100 * i as u32);
        }
        assert_eq!(
            rc_channels(&meters, 2000),
            Some(Outputs {
                steer_front: 0,
                steer_rear: 20,
                throttle: 40
            })
        );
        meters[1] = PulseMeter::default();
        assert_eq!(rc_channels(&meters, 2000), None);
    }
}
