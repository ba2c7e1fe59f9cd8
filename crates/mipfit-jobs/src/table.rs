//! The one formatter of a chain scored beside its baselines: per level, every method's mean
//! error and the chain's ratio to each baseline (below 1: the chain is better). As aligned text
//! (`mipfit eval`, the demo's `eval.txt`) or as Markdown rows (`docs/quality.md`).

/// A table whose first column is the chain and the others its baselines.
#[derive(Clone, Debug, PartialEq)]
pub struct RatioTable {
    /// Method names: the chain's, then the baselines'.
    pub columns: Vec<String>,
    /// What the rows' keys are (`level`, `mode`): the second column's header.
    pub key: String,
    pub rows: Vec<RatioRow>,
}

/// One level (or other key) of one map.
#[derive(Clone, Debug, PartialEq)]
pub struct RatioRow {
    /// The map (Markdown only; shown on its first level).
    pub group: String,
    /// The row's key: its level, or what [`RatioTable::key`] names.
    pub key: String,
    /// The level's size (text only).
    pub size: (u32, u32),
    /// One value per column.
    pub values: Vec<f64>,
}

impl RatioRow {
    /// The chain's value over column `j`'s, when that is positive.
    pub fn ratio(&self, j: usize) -> Option<f64> {
        let b = self.values[j];
        (b > 0.0).then(|| self.values[0] / b)
    }
}

impl RatioTable {
    /// Aligned text with a header line: `level  size  <chain> <baselines…> ÷<baseline>…`.
    pub fn to_text(&self) -> String {
        let n = self.columns.len();
        let ratio_widths: Vec<usize> = self.columns[1..]
            .iter()
            .map(|c| format!("÷{c}").chars().count() + 1)
            .collect();
        let mut s = format!("{:>5}  size        {:<10}", self.key, self.columns[0]);
        for c in &self.columns[1..] {
            s.push_str(&format!(" {c:<10}"));
        }
        for (j, c) in self.columns[1..].iter().enumerate() {
            let name = format!("÷{c}");
            if j + 2 == n {
                s.push_str(&format!(" {name}"));
            } else {
                s.push_str(&format!(" {name:<width$}", width = ratio_widths[j]));
            }
        }
        s.push('\n');
        for r in &self.rows {
            s.push_str(&format!(
                "{:>5}  {:<10} ",
                r.key,
                format!("{}x{}", r.size.0, r.size.1)
            ));
            for v in &r.values {
                s.push_str(&format!(" {v:<10.4e}"));
            }
            for j in 1..n {
                let q = r.ratio(j).map_or("-".to_string(), |q| format!("{q:.3}"));
                if j + 1 == n {
                    s.push_str(&format!(" {q}"));
                } else {
                    s.push_str(&format!(" {q:<width$}", width = ratio_widths[j - 1]));
                }
            }
            s.push('\n');
        }
        s
    }

    /// The Markdown header and rows: `| map | <key> | <methods…> | ÷<baseline>… |`.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("| map | {} |", self.key);
        for c in &self.columns {
            s.push_str(&format!(" {c} |"));
        }
        for c in &self.columns[1..] {
            s.push_str(&format!(" ÷{c} |"));
        }
        s.push_str("\n|---|---:|");
        for _ in 0..2 * self.columns.len() - 1 {
            s.push_str("---:|");
        }
        s.push('\n');
        for r in &self.rows {
            s.push_str(&format!("| {} | {} |", r.group, r.key));
            for v in &r.values {
                s.push_str(&format!(" {v:.4e} |"));
            }
            for j in 1..self.columns.len() {
                let q = r.ratio(j).map_or("–".to_string(), |q| format!("{q:.3}"));
                s.push_str(&format!(" {q} |"));
            }
            s.push('\n');
        }
        s
    }
}
