//! The test kit's tests, in one binary: that it catches what it should on hand-written models (`hand`), and
//! that every model of `rcbf-models` passes it (`models`).

mod hand;
mod models;
