//! `carve board BOARD.ron --out DIR`: writes `board.stl`, `outline.svg` and `mass.json`.

use std::path::PathBuf;

use crate::output::io_err;

use carve_board::{Board, BoardError};

/// Arguments of `carve board`.
#[derive(Debug, clap::Args)]
pub struct BoardArgs {
    /// The RON board file (see `scenarios/boards/` and `docs/board.md`).
    pub board: PathBuf,
    /// Output directory; created if missing. Must be empty unless `--force` is given.
    #[arg(long)]
    pub out: PathBuf,
    /// Write into a non-empty output directory, overwriting the three files.
    #[arg(long)]
    pub force: bool,
}

/// What can go wrong in `carve board`.
#[derive(Debug, thiserror::Error)]
pub enum BoardCmdError {
    /// The board file is unreadable or invalid.
    #[error(transparent)]
    Board(#[from] BoardError),
    /// The output directory cannot be used, or an output file cannot be written.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// Serialising the mass report failed.
    #[error("mass.json: {0}")]
    Json(#[from] serde_json::Error),
}

/// Runs `carve board`.
pub fn run(args: &BoardArgs) -> Result<(), BoardCmdError> {
    // Build first: a bad board file must not leave an empty output directory behind.
    let board = Board::from_file(&args.board)?;
    crate::output::prepare(&args.out, args.force)?;

    let stl = args.out.join("board.stl");
    let mut file = crate::output::create_file(&stl)?;
    board.write_stl(&mut file).map_err(io_err(&stl))?;
    file.commit().map_err(crate::output::OutputError::from)?;

    let svg = args.out.join("outline.svg");
    crate::output::write_file(&svg, board.outline_svg())?;

    let report = board.mass_report();
    let json = args.out.join("mass.json");
    let text = serde_json::to_string_pretty(&report)?;
    crate::output::write_file(&json, text + "\n")?;

    println!(
        "{}: {:.1} g, cog ({:.2}, {:.2}, {:.2}) mm, {} triangles, {} base elements, \
         waist {:.1} mm, base area {:.0} mm²",
        board.name,
        report.mass_kg * 1e3,
        report.cog_m[0] * 1e3,
        report.cog_m[1] * 1e3,
        report.cog_m[2] * 1e3,
        report.triangles,
        report.base_elements,
        report.waist_width_m * 1e3,
        report.base_area_m2 * 1e6
    );
    println!(
        "wrote {}, {}, {}",
        stl.display(),
        svg.display(),
        json.display()
    );
    Ok(())
}
