//! Library target of the examples package (the programs are in `[[example]]` targets).
