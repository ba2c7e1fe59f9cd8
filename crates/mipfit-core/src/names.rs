//! Names of the library's options: every enum a user picks on the command line, in a file's
//! metadata or in JSON carries its own name, its one-line help and its parsing, defined once
//! here and read by every front end (the CLI builds its flag parsers from [`Named`]).

/// An option value with a stable name (command line, KTX2 metadata, JSON).
pub trait Named: Copy + PartialEq + Send + Sync + 'static {
    /// Every value, in the order help texts list them.
    const ALL: &'static [Self];

    /// The stable name, e.g. `"toksvig"`.
    fn name(self) -> &'static str;

    /// One line for `--help`.
    fn help(self) -> &'static str;

    /// The value named `s`, if any.
    fn from_name(s: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.name() == s)
    }

    /// Every name, comma-separated (for messages).
    fn names() -> String {
        Self::ALL
            .iter()
            .map(|v| v.name())
            .collect::<Vec<_>>()
            .join(", ")
    }
}
