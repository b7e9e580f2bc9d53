//! Every course `.map` file (`shared/data/botlab/{maps,astar}`, see `shared/data/README.md`,
//! section ".map format") read, written back and re-read: the written text must equal
//! the original byte for byte, and the re-read grid the first one.
//!
//! One file is known not to match byte for byte; [`NOT_BYTE_EXACT`] says which and why,
//! and the test checks that the difference is exactly the one described. The data lives
//! beside the crate, not in it: without it the test fails and says where it looked.

use std::fs;
use std::path::{Path, PathBuf};

use botlab::mapping::map_file::{MapFileError, format_map, parse_map, read_map, write_map};

/// The folders of course maps, relative to the crate root.
const MAP_DIRS: [&str; 2] = ["../shared/data/botlab/maps", "../shared/data/botlab/astar"];

/// Files whose bytes the canonical writer cannot reproduce, with the reason.
const NOT_BYTE_EXACT: [(&str, &str); 1] = [(
    "wide.map",
    "row y=150 (line 152) ends with two spaces instead of one (so it is in the course \
     repository); the writer puts exactly one space after every value",
)];

/// The `.map` files of one folder, sorted; fails loudly when the folder is missing.
fn map_files(dir: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let entries = match fs::read_dir(&dir) {
        Ok(entries) => entries,
        Err(e) => {
            eprintln!(
                "REFERENCE DATA MISSING: cannot read {} ({e})",
                dir.display()
            );
            panic!(
                "reference data missing: looked for the course maps in {} ({e}); \
                 it should be the shared data folder beside the crate",
                dir.display()
            );
        }
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "map"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no .map files in {}", dir.display());
    files
}

/// The text with every run of spaces collapsed to one.
fn collapse_spaces(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if !(c == ' ' && out.ends_with(' ')) {
            out.push(c);
        }
    }
    out
}

#[test]
fn course_maps_round_trip_byte_for_byte() {
    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("map_files");
    fs::create_dir_all(&out_dir).unwrap();
    let mut checked = 0;
    for dir in MAP_DIRS {
        for path in map_files(dir) {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let original = fs::read_to_string(&path).unwrap();
            let grid = read_map(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(grid.cells.len(), grid.geometry.len(), "{name}");

            let written_path = out_dir.join(&name);
            write_map(&grid, &written_path).unwrap();
            let written = fs::read_to_string(&written_path).unwrap();
            assert_eq!(
                written,
                format_map(&grid),
                "{name}: write_map differs from format_map"
            );
            assert_eq!(
                read_map(&written_path).unwrap(),
                grid,
                "{name}: re-read grid differs"
            );

            match NOT_BYTE_EXACT.iter().find(|(n, _)| *n == name) {
                None => assert!(
                    written == original,
                    "{}: written text differs from the original",
                    path.display()
                ),
                Some((_, why)) => {
                    eprintln!("{name}: not byte for byte: {why}; grid equality checked");
                    assert_ne!(
                        written, original,
                        "{name} now matches: remove it from NOT_BYTE_EXACT"
                    );
                    assert_eq!(
                        written,
                        collapse_spaces(&original),
                        "{name}: differs by more than spaces"
                    );
                }
            }
            checked += 1;
        }
    }
    eprintln!("{checked} course maps checked");
}

#[test]
fn malformed_maps_are_reported_with_file_and_line() {
    let cases = [
        (
            "0 0 2 2 0.05 7\n1 2 \n3 4 \n",
            "bad.map:1: header has 6 fields, expected 5",
        ),
        (
            "0 0 2 2 five\n1 2 \n3 4 \n",
            "bad.map:1: header field meters_per_cell is `five`",
        ),
        (
            "0 0 2 2 0.05\n1 2 \n3 \n",
            "bad.map:3: row y=1 has 1 values, expected 2",
        ),
        (
            "0 0 2 2 0.05\n1 2 \n3 200 \n",
            "bad.map:3: row y=1, column x=1: 200 is outside the int8 range",
        ),
        (
            "0 0 2 2 0.05\n1 x \n3 4 \n",
            "bad.map:2: row y=0, column x=1: `x` is not an integer",
        ),
        (
            "0 0 2 2 0.05\n1 2 \n",
            "bad.map:3: the file ends after 1 rows, the header says 2",
        ),
        (
            "0 0 2 2 0.05\n1 2 \n3 4 \nend\n",
            "bad.map:4: `end` after the last row",
        ),
    ];
    for (text, want) in cases {
        let message = parse_map(text, "bad.map").unwrap_err().to_string();
        assert!(
            message.starts_with(want),
            "{text:?}: got `{message}`, want `{want}...`"
        );
    }
}

#[test]
fn unreadable_file_names_its_path() {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("no_such_dir/none.map");
    let e = read_map(&path).unwrap_err();
    assert!(matches!(e, MapFileError::Io { .. }));
    assert!(e.to_string().contains("no_such_dir/none.map"), "{e}");
}
