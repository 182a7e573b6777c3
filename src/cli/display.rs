//! `--display-server HOST:PORT`: a live preview in the tev HDR viewer, as pbrt-v4's.
//!
//! The packets are tev's IPC protocol as the `tev_client` crate writes them: one
//! CreateImage (channels R, G, B, named after the output file) when the render starts, then
//! UpdateImage packets with the whole image after every iteration, in strips of rows of at
//! most [`MAX_STRIP_FLOATS`] values (pbrt-v4 likewise sends tiles, keeping packets small).
//!
//! Sending happens on a thread of its own that always takes the newest image, so a slow
//! viewer delays neither the render nor, except for the last image, its end. A viewer that
//! is not there, or goes away, costs one warning; the render goes on.

use super::progress::Progress;
use crate::integrators::sppm::IterationImage;
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;
use tev_client::{PacketCreateImage, PacketUpdateImage, TevClient};

/// Largest number of floats in one UpdateImage packet (1 MiB of pixel data).
pub const MAX_STRIP_FLOATS: usize = 1 << 18;

/// How long connecting and each write may take before the viewer counts as gone.
const TIMEOUT: Duration = Duration::from_secs(10);

const CHANNELS: [&str; 3] = ["R", "G", "B"];

#[derive(Default)]
struct Slot {
    /// the newest image not yet sent, interleaved RGB
    pending: Option<Vec<f32>>,
    /// no more images will come
    done: bool,
    /// the viewer went away: nothing more is sent
    gone: bool,
}

struct Shared {
    slot: Mutex<Slot>,
    wake: Condvar,
}

/// A connection to tev with its sending thread.
pub struct Display {
    shared: Arc<Shared>,
    worker: Mutex<Option<JoinHandle<()>>>,
}

struct Sender {
    client: TevClient,
    name: String,
    address: String,
    width: usize,
    height: usize,
}

fn connect(address: &str) -> std::io::Result<TcpStream> {
    let mut last = std::io::Error::other("the name resolves to no address");
    for addr in address.to_socket_addrs()? {
        match TcpStream::connect_timeout(&addr, TIMEOUT) {
            Ok(s) => {
                s.set_write_timeout(Some(TIMEOUT))?;
                return Ok(s);
            }
            Err(e) => last = e,
        }
    }
    Err(last)
}

impl Sender {
    fn create(&mut self) -> std::io::Result<()> {
        self.client.send(PacketCreateImage {
            image_name: &self.name,
            grab_focus: true,
            width: self.width as u32,
            height: self.height as u32,
            channel_names: &CHANNELS,
        })
    }

    fn update(&mut self, rgb: &[f32]) -> std::io::Result<()> {
        let rows_per_strip = (MAX_STRIP_FLOATS / (3 * self.width).max(1)).max(1);
        for y0 in (0..self.height).step_by(rows_per_strip) {
            let rows = rows_per_strip.min(self.height - y0);
            let data = &rgb[3 * self.width * y0..3 * self.width * (y0 + rows)];
            self.client.send(PacketUpdateImage {
                image_name: &self.name,
                grab_focus: false,
                channel_names: &CHANNELS,
                channel_offsets: &[0, 1, 2],
                channel_strides: &[3, 3, 3],
                x: 0,
                y: y0 as u32,
                width: self.width as u32,
                height: rows as u32,
                data,
            })?;
        }
        Ok(())
    }

    /// Sends the newest image until told to stop; gives up (with one warning) on an error.
    fn serve(mut self, shared: &Shared, progress: &Progress) {
        loop {
            let (image, done) = {
                let mut slot = shared.slot.lock().unwrap_or_else(|e| e.into_inner());
                while slot.pending.is_none() && !slot.done {
                    slot = shared.wake.wait(slot).unwrap_or_else(|e| e.into_inner());
                }
                (slot.pending.take(), slot.done)
            };
            if let Some(img) = image {
                if let Err(e) = self.update(&img) {
                    shared.slot.lock().unwrap_or_else(|e| e.into_inner()).gone = true;
                    progress.warn(&format!(
                        "warning: the display server at {} went away ({e}); the render goes on without the preview",
                        self.address
                    ));
                    return;
                }
            }
            if done {
                return;
            }
        }
    }
}

impl Display {
    /// Connects to tev at `address` and creates the image `name` of `width` x `height`
    /// pixels; on failure warns once and returns `None`.
    pub fn connect(
        address: &str,
        name: &str,
        width: usize,
        height: usize,
        progress: Arc<Progress>,
    ) -> Option<Display> {
        // tev_client panics on names with a NUL (no file name has one, but be safe).
        let name = name.replace('\0', "");
        let mut sender = match connect(address) {
            Ok(stream) => Sender {
                client: TevClient::wrap(stream),
                name,
                address: address.to_string(),
                width,
                height,
            },
            Err(e) => {
                progress.warn(&format!(
                    "warning: cannot reach the display server at {address} ({e}); rendering without the preview"
                ));
                return None;
            }
        };
        if let Err(e) = sender.create() {
            progress.warn(&format!(
                "warning: the display server at {address} did not take the image ({e}); rendering without the preview"
            ));
            return None;
        }
        let shared = Arc::new(Shared {
            slot: Mutex::new(Slot::default()),
            wake: Condvar::new(),
        });
        let s2 = shared.clone();
        let worker = std::thread::Builder::new()
            .name("tev".into())
            .spawn(move || sender.serve(&s2, &progress))
            .ok()?;
        Some(Display {
            shared,
            worker: Mutex::new(Some(worker)),
        })
    }

    /// Hands over an iteration's image (replacing one not sent yet).
    pub fn show(&self, img: &IterationImage<'_>) {
        if self
            .shared
            .slot
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .gone
        {
            return;
        }
        let rgb: Vec<f32> = img.pixels.iter().flat_map(|p| p.to_array()).collect();
        let mut slot = self.shared.slot.lock().unwrap_or_else(|e| e.into_inner());
        slot.pending = Some(rgb);
        self.shared.wake.notify_one();
    }

    /// Sends the last image handed over and closes the connection.
    pub fn finish(&self) {
        {
            let mut slot = self.shared.slot.lock().unwrap_or_else(|e| e.into_inner());
            slot.done = true;
            self.shared.wake.notify_one();
        }
        let worker = self.worker.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(w) = worker {
            let _ = w.join();
        }
    }
}
