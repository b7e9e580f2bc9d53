//! Benchmark and evaluation harnesses, outside the algorithm folders: the course's A*
//! suite judged as the course judges it, the Moving AI benchmarks, the report's literal
//! particle filter (the baseline of the particle benchmark), the particle benchmark
//! itself, the relations metric of Kümmerle et al. for the Intel lab, and the suite of
//! generated worlds (`explore_suite`, its table and shards in `suite_table`).

pub mod course_report;
pub mod course_suite;
pub mod explore_suite;
pub mod movingai;
pub mod particle_bench;
pub mod relations;
pub mod report_baseline;
pub mod suite_cost;
pub mod suite_table;
