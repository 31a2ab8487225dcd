//! A command's latency over the serial link on a pseudo-terminal pair: from
//! `SerialDrive::send` on the PC's side to the virtual microcontroller (the link crate's
//! `Mcu`, as the firmware runs it) applying it. Both ends are real threads doing real
//! reads and writes on the pty; a UART adds the bytes' time on the wire (11 bytes at
//! 115 200 baud: 0.95 ms). Budget: well inside one frame period (14.3 ms).

use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use groundtrack_vehicle::serial::virtual_mcu::VirtualMcu;
use groundtrack_vehicle::serial::{BAUD, SerialLink};
use groundtrack_vehicle::{Drive, DriveCommand};

fn command_latency(c: &mut Criterion) {
    let mcu = VirtualMcu::on_pty(None).expect("pty");
    let link = SerialLink::open(mcu.path(), BAUD).expect("link");
    let mut drive = link.drive();
    let mut throttle = 0i8;
    c.bench_function("serial_link/command_to_applied", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                throttle = throttle % 100 + 1;
                let command = DriveCommand {
                    steer_front: 0,
                    steer_rear: 0,
                    throttle,
                };
                let start = Instant::now();
                drive.send(&command).expect("send");
                let (_, applied) = mcu.wait_for(Duration::from_millis(100), |m| {
                    m.status.applied.throttle == throttle
                });
                total += applied.expect("applied") - start;
            }
            total
        });
    });
}

criterion_group!(benches, command_latency);
criterion_main!(benches);
