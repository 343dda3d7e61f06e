//! The report being written: Markdown text, the figures saved beside it,
//! and the figures skipped with the reason (each also a line in the text).

use super::format::Table;
use crate::report::chart::{Chart, save_chart};
use std::path::{Path, PathBuf};

/// Markdown under construction plus its figures.
#[derive(Debug)]
pub struct Doc {
    pub md: String,
    /// Where figures go (`figures/` beside the Markdown file).
    figures_dir: PathBuf,
    /// Its name as linked from the Markdown.
    figures_link: String,
    /// PNG and SVG paths written.
    pub figures: Vec<PathBuf>,
    /// "what: why" of every figure not drawn.
    pub skipped: Vec<String>,
}

/// A file-name-safe version of a label.
pub fn slug(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

impl Doc {
    pub fn new(figures_dir: &Path) -> Self {
        Doc {
            md: String::new(),
            figures_dir: figures_dir.to_path_buf(),
            figures_link: figures_dir
                .file_name()
                .map_or("figures".into(), |n| n.to_string_lossy().into_owned()),
            figures: Vec::new(),
            skipped: Vec::new(),
        }
    }

    pub fn h1(&mut self, t: &str) {
        self.md.push_str(&format!("# {t}\n\n"));
    }

    pub fn h2(&mut self, t: &str) {
        self.md.push_str(&format!("## {t}\n\n"));
    }

    pub fn h3(&mut self, t: &str) {
        self.md.push_str(&format!("### {t}\n\n"));
    }

    /// A paragraph (a blank line after it).
    pub fn para(&mut self, t: &str) {
        self.md.push_str(t.trim_end());
        self.md.push_str("\n\n");
    }

    pub fn table(&mut self, t: &Table) {
        self.md.push_str(&t.render());
    }

    /// Save `chart` as `figures/<stem>.png|svg` and link it; a chart that
    /// cannot be drawn is skipped with the renderer's reason.
    pub fn figure(&mut self, stem: &str, caption: &str, chart: &Chart) {
        if let Some(p) = chart.panels.iter().find(|p| !p.has_data()) {
            self.skip(
                caption,
                &format!("panel \"{}\" has no data to draw", p.title),
            );
            return;
        }
        if let Err(e) = std::fs::create_dir_all(&self.figures_dir) {
            self.skip(caption, &format!("{}: {e}", self.figures_dir.display()));
            return;
        }
        match save_chart(chart, &self.figures_dir.join(stem)) {
            Ok(paths) => {
                self.md.push_str(&format!(
                    "![{caption}]({link}/{stem}.png)\n\n*{caption}* ([SVG]({link}/{stem}.svg))\n\n",
                    link = self.figures_link
                ));
                self.figures.extend(paths);
            }
            Err(e) => self.skip(caption, &e.to_string()),
        }
    }

    /// A figure not drawn: a line in the text and in the list of skips.
    pub fn skip(&mut self, what: &str, why: &str) {
        self.md
            .push_str(&format!("*{what}: not drawn ({why}).*\n\n"));
        self.skipped.push(format!("{what}: {why}"));
    }
}
