//! `--display-server`: the binary, run as a child process, sends its image to a small tev
//! stand-in listening on loopback that decodes tev's IPC packets.

use std::io::Read;
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::Command;
use std::thread::JoinHandle;
use std::time::Duration;

use crate::common::child::{exe, TempDir};

fn write_scene(dir: &TempDir, res: u32) -> PathBuf {
    let text = format!(
        r#"
LookAt 0 2 5  0 0.5 0  0 1 0
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ {res} ] "integer yresolution" [ {res} ]
Integrator "sppm" "integer numiterations" [ 4 ] "integer photonsperiteration" [ 2000 ]
    "float radius" [ 0.1 ]
WorldBegin
LightSource "point" "point from" [ 1 3 1 ] "rgb I" [ 10 10 10 ]
Material "matte" "rgb Kd" [ 0.6 0.6 0.6 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -5 0 -5  -5 0 5  5 0 5  5 0 -5 ]
Shape "sphere" "float radius" [ 0.5 ]
WorldEnd
"#
    );
    let p = dir.path("scene.pbrt");
    std::fs::write(&p, text).unwrap();
    p
}

/// What the stand-in viewer saw.
#[derive(Debug, Default)]
struct Viewer {
    name: String,
    width: usize,
    height: usize,
    channels: Vec<String>,
    /// the image as the updates left it, RGB interleaved
    pixels: Vec<f32>,
    creates: usize,
    updates: usize,
}

/// A little-endian reader over one packet.
struct Packet<'a>(&'a [u8]);

impl Packet<'_> {
    fn take(&mut self, n: usize) -> &[u8] {
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        a
    }
    fn u8(&mut self) -> u8 {
        self.take(1)[0]
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn string(&mut self) -> String {
        let end = self
            .0
            .iter()
            .position(|&b| b == 0)
            .expect("a NUL-terminated string");
        let s = String::from_utf8(self.0[..end].to_vec()).unwrap();
        self.0 = &self.0[end + 1..];
        s
    }
}

impl Viewer {
    fn create(&mut self, p: &mut Packet) {
        let _grab = p.u8();
        self.name = p.string();
        self.width = p.u32() as usize;
        self.height = p.u32() as usize;
        let n = p.u32();
        self.channels = (0..n).map(|_| p.string()).collect();
        self.pixels = vec![f32::NAN; 3 * self.width * self.height];
        self.creates += 1;
    }

    fn update(&mut self, p: &mut Packet) {
        let _grab = p.u8();
        assert_eq!(p.string(), self.name, "an update of another image");
        let n = p.u32() as usize;
        let names: Vec<String> = (0..n).map(|_| p.string()).collect();
        assert_eq!(names, ["R", "G", "B"]);
        let (x, y, w, h) = (
            p.u32() as usize,
            p.u32() as usize,
            p.u32() as usize,
            p.u32() as usize,
        );
        let offsets: Vec<i64> = (0..n).map(|_| p.i64()).collect();
        let strides: Vec<i64> = (0..n).map(|_| p.i64()).collect();
        let data: Vec<f32> =
            p.0.chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect();
        for c in 0..n {
            for j in 0..h {
                for i in 0..w {
                    let v = data[(offsets[c] + strides[c] * (j * w + i) as i64) as usize];
                    self.pixels[3 * ((y + j) * self.width + x + i) + c] = v;
                }
            }
        }
        self.updates += 1;
    }

    /// Reads packets until the connection closes.
    fn serve(mut stream: TcpStream) -> Viewer {
        let mut v = Viewer::default();
        let mut len = [0u8; 4];
        while stream.read_exact(&mut len).is_ok() {
            let n = u32::from_le_bytes(len) as usize;
            let mut body = vec![0u8; n - 4];
            stream.read_exact(&mut body).expect("a whole packet");
            let mut p = Packet(&body);
            match p.u8() {
                4 => v.create(&mut p),
                6 => v.update(&mut p),
                t => panic!("unexpected packet type {t}"),
            }
        }
        v
    }
}

fn listen() -> (TcpListener, String) {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap().to_string();
    (l, addr)
}

fn accept_one(l: TcpListener) -> JoinHandle<Viewer> {
    std::thread::spawn(move || {
        let (s, _) = l.accept().unwrap();
        s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
        Viewer::serve(s)
    })
}

fn warnings(stderr: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(stderr)
        .lines()
        .filter(|l| l.contains("warning"))
        .map(String::from)
        .collect()
}

#[test]
fn the_viewer_receives_the_final_image() {
    let dir = TempDir::new("display-final");
    // 300 x 300 pixels: more than one UpdateImage strip per image.
    let scene = write_scene(&dir, 300);
    let (listener, addr) = listen();
    let viewer = accept_one(listener);
    let img = dir.path("out.exr");
    let out = Command::new(exe())
        .arg(&scene)
        .arg("--outfile")
        .arg(&img)
        .args(["--display-server", &addr])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(warnings(&out.stderr).is_empty(), "{err}");
    let v = viewer.join().unwrap();
    assert_eq!(v.creates, 1);
    assert!(v.updates >= 2, "{} updates", v.updates);
    assert_eq!(v.name, img.display().to_string());
    assert_eq!(v.channels, ["R", "G", "B"]);
    let written = caustica::imageio::read_image(&img).unwrap().image;
    assert_eq!((v.width, v.height), (written.width, written.height));
    assert_eq!((v.width, v.height), (300, 300));
    let mut lit = 0;
    for (i, p) in written.pixels.iter().enumerate() {
        for (c, &b) in p.iter().enumerate() {
            let a = v.pixels[3 * i + c];
            assert!(
                (a - b).abs() <= 1e-6 * b.abs().max(1.0),
                "pixel {i} channel {c}: viewer {a}, file {b}"
            );
        }
        lit += usize::from(p[1] > 0.0);
    }
    assert!(lit > 1000, "a black image proves little");
}

#[test]
fn an_absent_viewer_gives_one_warning_and_the_render_goes_on() {
    let dir = TempDir::new("display-absent");
    let scene = write_scene(&dir, 16);
    // A port that nothing listens on any more.
    let (listener, addr) = listen();
    drop(listener);
    let img = dir.path("out.pfm");
    let out = Command::new(exe())
        .arg(&scene)
        .arg("--outfile")
        .arg(&img)
        .args(["--display-server", &addr])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let w = warnings(&out.stderr);
    assert_eq!(w.len(), 1, "{err}");
    assert!(
        w[0].contains(&addr) && w[0].contains("display server"),
        "{err}"
    );
    assert!(img.exists());
}

#[test]
fn a_viewer_that_goes_away_gives_one_warning() {
    let dir = TempDir::new("display-gone");
    let scene = write_scene(&dir, 64);
    let (listener, addr) = listen();
    // Read the CreateImage packet, then hang up with updates unread.
    let viewer = std::thread::spawn(move || {
        let (mut s, _) = listener.accept().unwrap();
        let mut len = [0u8; 4];
        s.read_exact(&mut len).unwrap();
        let mut body = vec![0u8; u32::from_le_bytes(len) as usize - 4];
        s.read_exact(&mut body).unwrap();
        assert_eq!(body[0], 4, "the first packet creates the image");
    });
    let img = dir.path("out.pfm");
    let out = Command::new(exe())
        .arg(&scene)
        .args(["--iterations", "200", "--outfile"])
        .arg(&img)
        .args(["--display-server", &addr])
        .output()
        .unwrap();
    viewer.join().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let w = warnings(&out.stderr);
    assert_eq!(w.len(), 1, "{err}");
    assert!(w[0].contains("went away"), "{err}");
    let written = caustica::imageio::read_image(&img).unwrap().image;
    assert_eq!(written.width, 64);
}
