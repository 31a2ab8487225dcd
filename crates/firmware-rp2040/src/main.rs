//! The vehicle's microcontroller on a Raspberry Pi Pico: the pins around
//! `groundtrack_link::Mcu`, which holds all the behaviour (pass-through, commands, clamps,
//! watchdog, debouncing, status) and is tested on the host. This file only reads the pins,
//! keeps the time and writes the servo pulses.
//!
//! | pin | what |
//! |---|---|
//! | GP0 (pin 1) | UART0 TX → the PC's RX (a 3.3 V USB-serial adapter), 115 200 8N1 |
//! | GP1 (pin 2) | UART0 RX ← the PC's TX |
//! | GP2 (pin 4) | front steering servo, PWM 50 Hz |
//! | GP3 (pin 5) | rear steering servo, PWM 50 Hz |
//! | GP4 (pin 6) | ESC (throttle), PWM 50 Hz |
//! | GP6 (pin 9) | RC receiver, front steering channel |
//! | GP7 (pin 10) | RC receiver, rear steering channel |
//! | GP8 (pin 11) | RC receiver, throttle channel |
//! | GP10 (pin 14) | REC button to ground |
//! | GP11 (pin 15) | STOP button to ground |
//! | GP12 (pin 16) | PLAY button to ground |
//! | GP25 | the Pico's LED: on while autonomous |
//!
//! The RC pulses are timed by polling their pins every pass of the main loop (a few
//! microseconds; a servo unit is 5 µs). The UART's 32-byte FIFOs take a whole frame each
//! way, so the loop never waits for the wire. The RP2040's own watchdog resets the board
//! if the loop stops for 50 ms; after a reset the outputs send no pulses until the first
//! tick, and the MCU logic starts stopped.

#![no_std]
#![no_main]

use embedded_hal::digital::{InputPin, OutputPin};
use embedded_hal::pwm::SetDutyCycle;
use fugit::{ExtU32, RateExtU32};
use groundtrack_link::servo::{self, PERIOD_US, PulseMeter};
use groundtrack_link::wire::MAX_FRAME;
use groundtrack_link::{Buttons, Mcu, Mode, RawInputs};
use panic_halt as _;
use rp_pico::entry;
use rp_pico::hal::uart::{DataBits, StopBits, UartConfig, UartPeripheral};
use rp_pico::hal::{self, Clock, pac};

/// The PWM counter's divider: 125 MHz / 125 = one count a microsecond.
const PWM_DIVIDER: u8 = 125;

#[entry]
fn main() -> ! {
    // Without its peripherals or clocks the board can do nothing: halt (outputs silent).
    let Some(mut pac) = pac::Peripherals::take() else {
        panic!()
    };
    let mut watchdog = hal::Watchdog::new(pac.WATCHDOG);
    let Ok(clocks) = hal::clocks::init_clocks_and_plls(
        rp_pico::XOSC_CRYSTAL_FREQ,
        pac.XOSC,
        pac.CLOCKS,
        pac.PLL_SYS,
        pac.PLL_USB,
        &mut pac.RESETS,
        &mut watchdog,
    ) else {
        panic!()
    };
    let timer = hal::Timer::new(pac.TIMER, &mut pac.RESETS, &clocks);
    let sio = hal::Sio::new(pac.SIO);
    let pins = rp_pico::Pins::new(
        pac.IO_BANK0,
        pac.PADS_BANK0,
        sio.gpio_bank0,
        &mut pac.RESETS,
    );

    let uart_pins = (pins.gpio0.into_function(), pins.gpio1.into_function());
    let Ok(uart) = UartPeripheral::new(pac.UART0, uart_pins, &mut pac.RESETS).enable(
        UartConfig::new(115_200.Hz(), DataBits::Eight, None, StopBits::One),
        clocks.peripheral_clock.freq(),
    ) else {
        panic!()
    };

    // Servo pulses: 50 Hz, the duty in microseconds. GP2 and GP3 are slice 1's A and B,
    // GP4 is slice 2's A.
    let mut slices = hal::pwm::Slices::new(pac.PWM, &mut pac.RESETS);
    slices.pwm1.set_div_int(PWM_DIVIDER);
    slices.pwm1.set_top(PERIOD_US - 1);
    slices.pwm1.enable();
    slices.pwm2.set_div_int(PWM_DIVIDER);
    slices.pwm2.set_top(PERIOD_US - 1);
    slices.pwm2.enable();
    slices.pwm1.channel_a.output_to(pins.gpio2);
    slices.pwm1.channel_b.output_to(pins.gpio3);
    slices.pwm2.channel_a.output_to(pins.gpio4);

    let mut rc_front = pins.gpio6.into_floating_input();
    let mut rc_rear = pins.gpio7.into_floating_input();
    let mut rc_throttle = pins.gpio8.into_floating_input();
    let mut rec = pins.gpio10.into_pull_up_input();
    let mut stop = pins.gpio11.into_pull_up_input();
    let mut play = pins.gpio12.into_pull_up_input();
    let mut led = pins.led.into_push_pull_output();

    watchdog.start(50.millis());
    let mut mcu = Mcu::default();
    let mut meters = [PulseMeter::default(); 3];
    let mut out = [0u8; MAX_FRAME];
    let mut ticked_ms = None;
    loop {
        watchdog.feed();
        let now = timer.get_counter().ticks();
        let (now_us, now_ms) = (now as u32, (now / 1000) as u32);
        // Reading a pin of the RP2040 cannot fail (the error type is Infallible).
        let levels = [
            rc_front.is_high().unwrap_or(false),
            rc_rear.is_high().unwrap_or(false),
            rc_throttle.is_high().unwrap_or(false),
        ];
        for (meter, level) in meters.iter_mut().zip(levels) {
            meter.sample(level, now_us);
        }
        let mut byte = [0u8; 1];
        while let Ok(1) = uart.read_raw(&mut byte) {
            mcu.receive(byte[0], now_ms);
        }
        if ticked_ms == Some(now_ms) {
            continue;
        }
        ticked_ms = Some(now_ms);
        let raw = RawInputs {
            buttons: Buttons {
                rec: rec.is_low().unwrap_or(false),
                stop: stop.is_low().unwrap_or(false),
                play: play.is_low().unwrap_or(false),
            },
            rc: servo::rc_channels(&meters, now_us),
        };
        let tick = mcu.tick(now_ms, raw);
        let [front, rear, throttle] = servo::pulses_us(tick.outputs);
        let _ = slices.pwm1.channel_a.set_duty_cycle(front);
        let _ = slices.pwm1.channel_b.set_duty_cycle(rear);
        let _ = slices.pwm2.channel_a.set_duty_cycle(throttle);
        let _ = if mcu.status().mode == Mode::Autonomous {
            led.set_high()
        } else {
            led.set_low()
        };
        while let Some(frame) = mcu.outgoing(&mut out) {
            uart.write_full_blocking(frame);
        }
    }
}
