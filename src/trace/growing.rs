//! A path that grows while a run goes, sent to rerun in pieces, one column per piece.
//!
//! Logging the whole path at every update sends data quadratic in its length, one log call an
//! update: a Fig. 8 recording's three growing paths (the tool centre in 3D, and the tool
//! centre and the compensated points from above) made 1155 log calls that re-sent about
//! 0.9 million points (7 MB), 8 % of a whole `run`. A [`GrowingPath`] buffers its updates;
//! each time the recording sends its columns (every 200 periods), the buffered updates become
//! one piece, sent as one column of the piece's states. A point is in at most the rows of its
//! own piece and the first row of the next, so a path of n points sends O(n) points in a call
//! per batch.
//!
//! Piece `k` is the entity `<path>/live/<k>`. It starts at the last point of the piece before
//! it, so a line strip drawn piece by piece is unbroken. Scrubbing the timeline shows each
//! piece as it stood at the cursor: the path up to it. When the run ends,
//! [`GrowingPath::clear`] clears `<path>/live` and the caller logs the whole path on `<path>`
//! itself.

use rerun::{
    AsComponents, Clear, EntityPath, RecordingStream, RecordingStreamResult, SerializationResult,
    SerializedComponentColumn, TimeColumn,
};

/// The points of a growing path, its updates not yet sent, and what rerun has of it.
#[derive(Debug)]
pub struct GrowingPath<P> {
    /// The entity whose `live/<k>` children hold the pieces.
    path: String,
    /// The timeline the updates are stamped on (a duration in s).
    timeline: &'static str,
    points: Vec<P>,
    /// The updates not yet sent: when (s), and how many points the path had then.
    updates: Vec<(f64, usize)>,
    /// How many points the path had at the last update sent.
    sent: usize,
    /// Pieces sent.
    pieces: usize,
}

/// A piece: the times of its updates (s), and the path's points in the piece at each.
type Piece<'a, P> = (Vec<f64>, Vec<&'a [P]>);

impl<P: Copy> GrowingPath<P> {
    /// An empty path whose pieces go under `path`, its updates on `timeline`.
    pub fn new(path: &str, timeline: &'static str) -> Self {
        Self {
            path: path.to_owned(),
            timeline,
            points: Vec::new(),
            updates: Vec::new(),
            sent: 0,
            pieces: 0,
        }
    }

    /// Adds a point.
    pub fn push(&mut self, point: P) {
        self.points.push(point);
    }

    /// Marks the path as it stands as its state at `time_s` (s), to be sent by [`Self::send`].
    pub fn update(&mut self, time_s: f64) {
        self.updates.push((time_s, self.points.len()));
    }

    /// Sends the buffered updates as the next piece: its `style` once, statically, and one
    /// column of its states (the rows `columns` makes of the piece's points at each update).
    /// Updates that added no point send nothing.
    pub fn send<A, C>(
        &mut self,
        rec: &RecordingStream,
        style: &A,
        columns: impl Fn(Vec<&[P]>) -> SerializationResult<C>,
    ) -> RecordingStreamResult<()>
    where
        A: AsComponents,
        C: IntoIterator<Item = SerializedComponentColumn>,
    {
        if let Some((times_s, rows)) = self.next_piece() {
            let entity = EntityPath::from(format!("{}/live/{}", self.path, self.pieces));
            rec.log_static(entity.clone(), style)?;
            let times = TimeColumn::new_duration_secs(self.timeline, times_s);
            rec.send_columns(entity, [times], columns(rows)?)?;
        }
        self.piece_sent();
        Ok(())
    }

    /// Clears every piece, at the stream's current time: the whole path replaces them.
    pub fn clear(&self, rec: &RecordingStream) -> RecordingStreamResult<()> {
        rec.log(format!("{}/live", self.path), &Clear::recursive())
    }

    /// The piece the buffered updates make, if they added any point: from the last point of
    /// the piece before (so that pieces join), at each update the points up to it.
    fn next_piece(&self) -> Option<Piece<'_, P>> {
        let &(_, last) = self.updates.last()?;
        if last == self.sent {
            return None;
        }
        let start = self.sent.saturating_sub(1);
        Some(
            self.updates
                .iter()
                .map(|&(time_s, len)| (time_s, &self.points[start..len]))
                .unzip(),
        )
    }

    /// Forgets the sent updates.
    fn piece_sent(&mut self) {
        if let Some(&(_, last)) = self.updates.last()
            && last > self.sent
        {
            self.sent = last;
            self.pieces += 1;
        }
        self.updates.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A path of `n` points growing by `growth` points an update, sent every `batch` updates:
    /// the final row of every piece sent.
    fn pieces(n: usize, growth: usize, batch: usize) -> (Vec<Vec<usize>>, usize) {
        let mut path = GrowingPath::new("path", "time");
        let (mut finals, mut total) = (Vec::new(), 0);
        let mut updates = 0;
        while path.points.len() < n {
            for _ in 0..growth.min(n - path.points.len()) {
                path.push(path.points.len());
            }
            path.update(updates as f64);
            updates += 1;
            if updates % batch == 0 || path.points.len() == n {
                if let Some((times, rows)) = path.next_piece() {
                    assert_eq!(times.len(), rows.len());
                    // Each row extends the one before it.
                    for pair in rows.windows(2) {
                        assert!(pair[1].starts_with(pair[0]), "{pair:?}");
                    }
                    total += rows.iter().map(|row| row.len()).sum::<usize>();
                    finals.push(rows.last().unwrap().to_vec());
                }
                path.piece_sent();
            }
        }
        (finals, total)
    }

    /// Drawn piece by piece, the pieces' final states hold every point in order, each piece
    /// after the first starting on the point the one before ended with.
    #[test]
    fn the_pieces_join_into_the_whole_path() {
        for (n, growth, batch) in [(400, 1, 20), (3800, 10, 20), (7, 3, 2), (1, 1, 5)] {
            let (finals, _) = pieces(n, growth, batch);
            let mut joined: Vec<usize> = finals[0].clone();
            for pair in finals.windows(2) {
                assert_eq!(pair[1][0], *pair[0].last().unwrap(), "pieces join");
                joined.extend(&pair[1][1..]);
            }
            assert_eq!(joined, (0..n).collect::<Vec<_>>(), "n {n}, growth {growth}");
        }
    }

    /// A point is sent in at most the rows of its own piece and the first of the next: at
    /// most `batch + 1` times, where the whole path at every update sends it up to `n` times.
    #[test]
    fn what_is_sent_is_linear_in_the_path() {
        for (n, growth, batch) in [(400, 1, 20), (3800, 10, 20), (1000, 3, 7)] {
            let (_, total) = pieces(n, growth, batch);
            assert!(total <= (batch + 1) * n, "n {n}: {total} points sent");
        }
    }

    /// Updates that add no point (the compensated points before the contact) send no piece.
    #[test]
    fn updates_without_new_points_send_nothing() {
        let mut path: GrowingPath<u8> = GrowingPath::new("path", "time");
        path.update(0.0);
        path.update(1.0);
        assert!(path.next_piece().is_none());
        path.piece_sent();
        path.push(1);
        path.update(2.0);
        let (times, rows) = path.next_piece().unwrap();
        assert_eq!((times, rows), (vec![2.0], vec![&[1u8][..]]));
        path.piece_sent();
        path.update(3.0);
        assert!(path.next_piece().is_none());
        assert_eq!(path.pieces, 1);
    }
}
