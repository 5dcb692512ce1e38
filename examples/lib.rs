//! The package of rcbf's examples (`paper`, `tutorial`, `campaign`, ...); it has no library of its own.
