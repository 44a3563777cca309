//! The file under a recording: between flushes it holds what the MCAP writer wrote in memory;
//! at each flush it writes that, and after it a provisional end — a Data End record, a Footer
//! without a summary and the closing magic — that the next flush overwrites. So the file on
//! disk is a complete MCAP file at every moment but the few milliseconds of a flush's write:
//! a recording killed with SIGKILL reads back with the official readers (which look for the
//! footer first, and read linearly when it points at no summary) up to its last flush. The
//! real summary and footer replace the provisional end when the recording is finished.

use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};

/// Data End (opcode 0x0F, length 4, CRC 0: not computed), Footer (opcode 0x02, length 20, no
/// summary: summary start 0, summary offset start 0, CRC 0), then the magic.
pub(crate) const PROVISIONAL_END: [u8; 13 + 29 + 8] = {
    let mut b = [0u8; 50];
    b[0] = 0x0F;
    b[1] = 4;
    b[13] = 0x02;
    b[14] = 20;
    let magic = *b"\x89MCAP0\r\n";
    let mut i = 0;
    while i < 8 {
        b[42 + i] = magic[i];
        i += 1;
    }
    b
};

/// Past this much buffered, the file is also written (with its provisional end) when the MCAP
/// writer closes a chunk — the one place it seeks to the end, at a record boundary — so that a
/// headless recording running many times faster than real time does not hold a second of
/// wall time in memory.
const COMMIT_AT_BYTES: usize = 8 << 20;

/// A file written in flushes, with a provisional end after each.
#[derive(Debug)]
pub(super) struct TailWriter {
    file: File,
    /// Bytes of the file that are final: everything before the provisional end.
    committed: u64,
    /// What was written after `committed` since the last flush.
    buf: Vec<u8>,
    /// The writer's position, in the file's terms.
    pos: u64,
    closed: bool,
    commit_at: usize,
}

impl TailWriter {
    pub(super) fn new(file: File) -> Self {
        TailWriter {
            file,
            committed: 0,
            buf: Vec::with_capacity(1 << 20),
            pos: 0,
            closed: false,
            commit_at: COMMIT_AT_BYTES,
        }
    }

    /// Writes what is buffered at its place, then the provisional end (`provisional`) or
    /// nothing more (the file is finished), and cuts the file there.
    fn commit(&mut self, provisional: bool) -> io::Result<()> {
        self.file.seek(SeekFrom::Start(self.committed))?;
        self.file.write_all(&self.buf)?;
        self.committed += self.buf.len() as u64;
        self.buf.clear();
        let mut len = self.committed;
        if provisional {
            self.file.write_all(&PROVISIONAL_END)?;
            len += PROVISIONAL_END.len() as u64;
        }
        self.file.set_len(len)?;
        self.file.flush()
    }

    /// Writes the rest (the real summary and footer) without a provisional end.
    pub(super) fn close(mut self) -> io::Result<()> {
        self.closed = true;
        self.commit(false)
    }
}

impl Write for TailWriter {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        let Some(at) = self.pos.checked_sub(self.committed) else {
            return Err(io::Error::other(
                "recording: a write into the part of the file already flushed",
            ));
        };
        let at = at as usize;
        if self.buf.len() < at {
            self.buf.resize(at, 0);
        }
        let overlap = (self.buf.len() - at).min(data.len());
        self.buf[at..at + overlap].copy_from_slice(&data[..overlap]);
        self.buf.extend_from_slice(&data[overlap..]);
        self.pos += data.len() as u64;
        Ok(data.len())
    }

    /// A flush point of the recording: everything so far goes to the file, with the
    /// provisional end after it.
    fn flush(&mut self) -> io::Result<()> {
        self.commit(true)
    }
}

impl Seek for TailWriter {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        let end = self.committed as i128 + self.buf.len() as i128;
        let target = match to {
            SeekFrom::Start(n) => n as i128,
            SeekFrom::End(d) => end + d as i128,
            SeekFrom::Current(d) => self.pos as i128 + d as i128,
        };
        if target < self.committed as i128 {
            return Err(io::Error::other(
                "recording: a seek into the part of the file already flushed",
            ));
        }
        self.pos = target as u64;
        if to == SeekFrom::End(0) && self.buf.len() >= self.commit_at {
            // A chunk was just closed: a record boundary.
            self.commit(true)?;
        }
        Ok(self.pos)
    }
}

impl Drop for TailWriter {
    /// A recording dropped without `finish` (the MCAP writer finishes itself on drop, into
    /// the buffer): write it out.
    fn drop(&mut self) {
        if !self.closed {
            let _ = self.commit(false);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    #[test]
    fn each_flush_leaves_a_complete_file_and_close_removes_the_provisional_end() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("t.bin");
        let mut w = TailWriter::new(File::create(&path).expect("file"));
        w.write_all(b"HEADER--").expect("write");
        w.flush().expect("flush");
        let read = || {
            let mut v = Vec::new();
            File::open(&path)
                .expect("file")
                .read_to_end(&mut v)
                .expect("read");
            v
        };
        assert_eq!(read(), [&b"HEADER--"[..], &PROVISIONAL_END].concat());
        // A chunk written with a placeholder length, patched by seeking back: nothing reaches
        // the file until the flush, and then the patched bytes.
        let start = w.stream_position().expect("pos");
        w.write_all(b"C?\x00data").expect("write");
        assert_eq!(
            read().len(),
            8 + PROVISIONAL_END.len(),
            "unflushed: the file is as it was"
        );
        w.seek(SeekFrom::Start(start + 1)).expect("seek");
        w.write_all(b"4").expect("patch");
        w.seek(SeekFrom::End(0)).expect("seek");
        assert!(
            w.seek(SeekFrom::Start(3)).is_err(),
            "the flushed part is final"
        );
        w.seek(SeekFrom::End(0)).expect("seek");
        w.flush().expect("flush");
        assert_eq!(
            read(),
            [&b"HEADER--C4\x00data"[..], &PROVISIONAL_END].concat()
        );
        // Finishing with less than the provisional end's length cuts the file after it.
        w.write_all(b"END").expect("write");
        w.close().expect("close");
        assert_eq!(read(), b"HEADER--C4\x00dataEND");
        assert_eq!(&PROVISIONAL_END[42..], b"\x89MCAP0\r\n");
    }

    #[test]
    fn a_large_buffer_is_written_when_a_chunk_closes() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("t.bin");
        let mut w = TailWriter::new(File::create(&path).expect("file"));
        w.commit_at = 4;
        w.write_all(b"ab").expect("write");
        w.seek(SeekFrom::End(0)).expect("seek");
        assert_eq!(
            std::fs::metadata(&path).expect("meta").len(),
            0,
            "below the size"
        );
        w.write_all(b"cdef").expect("write");
        w.seek(SeekFrom::End(0)).expect("seek");
        let on_disk = std::fs::read(&path).expect("read");
        assert_eq!(on_disk, [&b"abcdef"[..], &PROVISIONAL_END].concat());
        assert!(
            w.seek(SeekFrom::Start(2)).is_err(),
            "what was written is final"
        );
    }
}
