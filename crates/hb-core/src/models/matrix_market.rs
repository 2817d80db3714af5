//! Matrix Market files (real or integer; coordinate or array; general, symmetric or
//! skew-symmetric), read with the line of every error, for a model's `n x n` matrices.

/// A parsed file: its size and its entries, 0-based, in the file's order, each symmetric
/// file's off-diagonal entry followed by its mirror (duplicates are the caller's to sum).
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixMarket {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// `(i, j, value)`, 0-based.
    pub entries: Vec<(usize, usize, f64)>,
}

/// An error at a line of the file (1-based; 0 for the file as a whole).
#[derive(Debug, Clone, PartialEq)]
pub struct MmError {
    /// The line.
    pub line: usize,
    /// What is wrong and what is allowed.
    pub message: String,
}

fn at(line: usize, message: impl Into<String>) -> MmError {
    MmError {
        line,
        message: message.into(),
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Symmetry {
    General,
    Symmetric,
    Skew,
}

/// Parses the text of a Matrix Market file whose matrix must be `n x n`.
///
/// # Errors
/// A byte-order mark, a header other than `%%MatrixMarket matrix coordinate|array
/// real|integer general|symmetric|skew-symmetric`, a size other than `n x n`, an entry count
/// that differs from the size line's, an index outside `1..=n`, an entry above the diagonal of
/// a (skew-)symmetric file, a value that is not a finite number: each with its line.
pub fn parse(text: &str, n: usize) -> Result<MatrixMarket, MmError> {
    if text.starts_with('\u{feff}') {
        return Err(at(
            1,
            "starts with a byte-order mark (U+FEFF): save the file as UTF-8 without a BOM",
        ));
    }
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let (_, header) = lines
        .next()
        .ok_or_else(|| at(0, "is empty: must start with a `%%MatrixMarket` header"))?;
    let words: Vec<String> = header
        .split_whitespace()
        .map(str::to_ascii_lowercase)
        .collect();
    let expected = "must be `%%MatrixMarket matrix coordinate|array real|integer general|symmetric|skew-symmetric`";
    if words.len() != 5 || words[0] != "%%matrixmarket" || words[1] != "matrix" {
        return Err(at(1, format!("header `{header}`: {expected}")));
    }
    let coordinate = match words[2].as_str() {
        "coordinate" => true,
        "array" => false,
        other => return Err(at(1, format!("format `{other}`: {expected}"))),
    };
    let integer = match words[3].as_str() {
        "real" | "double" => false,
        "integer" => true,
        other => {
            return Err(at(
                1,
                format!("field `{other}`: a model's matrix holds real numbers; {expected}"),
            ))
        }
    };
    let symmetry = match words[4].as_str() {
        "general" => Symmetry::General,
        "symmetric" => Symmetry::Symmetric,
        "skew-symmetric" => Symmetry::Skew,
        other => return Err(at(1, format!("symmetry `{other}`: {expected}"))),
    };
    let mut data = lines.filter(|(_, l)| !l.is_empty() && !l.starts_with('%'));
    let (size_line, size) = data
        .next()
        .ok_or_else(|| at(0, "has no size line after the header"))?;
    let dims: Vec<usize> = size
        .split_whitespace()
        .map(|w| w.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| at(size_line, format!("size line `{size}`: must be integers")))?;
    let want = if coordinate { 3 } else { 2 };
    if dims.len() != want {
        return Err(at(
            size_line,
            format!(
                "size line `{size}`: must be {}",
                if coordinate {
                    "`rows columns entries`"
                } else {
                    "`rows columns`"
                }
            ),
        ));
    }
    let (rows, cols) = (dims[0], dims[1]);
    if rows != n || cols != n {
        return Err(at(
            size_line,
            format!("the matrix is {rows} x {cols}: must be n x n = {n} x {n} (the model's dofs)"),
        ));
    }
    let value = |line: usize, w: &str| -> Result<f64, MmError> {
        let v = if integer {
            w.parse::<i64>().map(|v| v as f64).ok()
        } else {
            w.parse::<f64>().ok()
        };
        match v {
            Some(v) if v.is_finite() => Ok(v),
            _ => Err(at(line, format!("value `{w}`: must be a finite number"))),
        }
    };
    let mut entries = Vec::new();
    let mut push = |line: usize, i: usize, j: usize, v: f64| -> Result<(), MmError> {
        match symmetry {
            Symmetry::General => entries.push((i, j, v)),
            _ if i < j => {
                return Err(at(
                    line,
                    format!(
                        "entry ({}, {}) lies above the diagonal: a symmetric or skew-symmetric file stores the lower triangle only",
                        i + 1,
                        j + 1
                    ),
                ))
            }
            Symmetry::Skew if i == j => {
                return Err(at(
                    line,
                    format!("entry ({0}, {0}) on the diagonal of a skew-symmetric file", i + 1),
                ))
            }
            Symmetry::Symmetric => {
                entries.push((i, j, v));
                if i != j {
                    entries.push((j, i, v));
                }
            }
            Symmetry::Skew => {
                entries.push((i, j, v));
                entries.push((j, i, -v));
            }
        }
        Ok(())
    };
    let mut count = 0;
    if coordinate {
        let nnz = dims[2];
        for (line, l) in data {
            let w: Vec<&str> = l.split_whitespace().collect();
            if w.len() != 3 {
                return Err(at(line, format!("entry `{l}`: must be `row column value`")));
            }
            let index = |s: &str| -> Result<usize, MmError> {
                match s.parse::<usize>() {
                    Ok(k) if (1..=n).contains(&k) => Ok(k - 1),
                    _ => Err(at(
                        line,
                        format!("index `{s}` of entry `{l}`: must be an integer from 1 to {n} (the header's size)"),
                    )),
                }
            };
            let (i, j) = (index(w[0])?, index(w[1])?);
            push(line, i, j, value(line, w[2])?)?;
            count += 1;
            if count > nnz {
                return Err(at(
                    line,
                    format!("more entries than the {nnz} the size line declares"),
                ));
            }
        }
        if count != nnz {
            return Err(at(
                0,
                format!("has {count} entries: the size line declares {nnz}"),
            ));
        }
    } else {
        // Column by column; a (skew-)symmetric file lists the lower triangle.
        let mut cells = Vec::new();
        for j in 0..n {
            let first = match symmetry {
                Symmetry::General => 0,
                Symmetry::Symmetric => j,
                Symmetry::Skew => j + 1,
            };
            cells.extend((first..n).map(|i| (i, j)));
        }
        let mut cells = cells.into_iter();
        for (line, l) in data {
            let Some((i, j)) = cells.next() else {
                return Err(at(
                    line,
                    format!("more values than a {n} x {n} array holds"),
                ));
            };
            push(line, i, j, value(line, l)?)?;
            count += 1;
        }
        if cells.next().is_some() {
            return Err(at(
                0,
                format!("has {count} values: too few for a {n} x {n} array"),
            ));
        }
    }
    Ok(MatrixMarket {
        rows,
        cols,
        entries,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symmetric_entries_are_mirrored_in_order() {
        let m = parse(
            "%%MatrixMarket matrix coordinate real symmetric\n% c\n2 2 2\n1 1 2.0\n2 1 -1\n",
            2,
        )
        .unwrap();
        assert_eq!(m.entries, vec![(0, 0, 2.0), (1, 0, -1.0), (0, 1, -1.0)]);
    }

    #[test]
    fn errors_name_the_line() {
        let cases = [
            (
                "%%MatrixMarket matrix coordinate real general\n3 3 1\n1 1 1\n",
                2,
                "3 x 3",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1\n3 1 1\n",
                4,
                "from 1 to 2",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1\n",
                0,
                "declares 2",
            ),
            (
                "%%MatrixMarket matrix coordinate real symmetric\n2 2 1\n1 2 1\n",
                3,
                "above the diagonal",
            ),
            (
                "%%MatrixMarket matrix coordinate complex general\n2 2 1\n1 1 1 0\n",
                1,
                "real numbers",
            ),
            (
                "\u{feff}%%MatrixMarket matrix coordinate real general\n",
                1,
                "byte-order mark",
            ),
            (
                "%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 nan\n",
                3,
                "finite",
            ),
            (
                "%%MatrixMarket matrix array real general\n2 2\n1\n0\n0\n",
                0,
                "too few",
            ),
        ];
        for (text, line, words) in cases {
            let e = parse(text, 2).unwrap_err();
            assert_eq!(e.line, line, "{e:?}");
            assert!(e.message.contains(words), "{e:?} should say {words}");
        }
    }

    #[test]
    fn array_files_are_read_by_columns() {
        let m = parse(
            "%%MatrixMarket matrix array real general\n2 2\n1\n3\n2\n4\n",
            2,
        )
        .unwrap();
        assert_eq!(
            m.entries,
            vec![(0, 0, 1.0), (1, 0, 3.0), (0, 1, 2.0), (1, 1, 4.0)]
        );
    }
}
