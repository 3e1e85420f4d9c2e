//! Draws a [`Model`] with ratatui: the pane layout for the terminal's size (panes collapse on
//! small terminals: at 80×24 the chart shrinks and the process table drops its less needed
//! columns), the process table, the tip chart, the bolt lights and the log.

use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Cell, Chart, Dataset, GraphType, Paragraph, Row, Table};

use super::model::{BoltRow, Light, Model, Pane, ProcRow};
use crate::latency::hist::fmt_ns;

/// Where each pane goes; `None` for a pane collapsed away.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Areas {
    /// The title line.
    pub header: Rect,
    /// The process table.
    pub procs: Rect,
    /// The tip pane (chart and figures).
    pub tip: Option<Rect>,
    /// The bolt lights.
    pub bolts: Option<Rect>,
    /// The log.
    pub log: Option<Rect>,
    /// The key help line.
    pub footer: Rect,
}

/// A terminal at least this wide gets every process column.
pub const WIDE: u16 = 118;

/// The layout of a terminal of `area` for `procs` processes and `bolts` bolts.
pub fn layout(area: Rect, procs: usize, bolts: usize) -> Areas {
    let procs_h = (procs as u16 + 3).min(area.height.saturating_sub(2));
    let [header, procs_r, rest, footer] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(procs_h),
        Constraint::Fill(1),
        Constraint::Length(1),
    ])
    .areas(area);
    let bolts_h = bolts as u16 + 2;
    // The middle band: the tip chart beside the bolts; tall terminals give the chart room.
    let mid_h = if area.height >= 40 {
        bolts_h.max(16)
    } else {
        bolts_h.max(6)
    };
    let (mid, log) = if rest.height >= mid_h + 3 {
        let [m, l] = Layout::vertical([Constraint::Length(mid_h), Constraint::Fill(1)]).areas(rest);
        (Some(m), Some(l))
    } else if rest.height >= 3 {
        (Some(rest), None)
    } else {
        (None, None)
    };
    let (tip, bolts_r) = match mid {
        Some(m) => {
            let bw = if area.width >= WIDE { 64 } else { 40 }.min(m.width);
            let [t, b] = Layout::horizontal([Constraint::Fill(1), Constraint::Length(bw)]).areas(m);
            (Some(t).filter(|t| t.width >= 20), Some(b))
        }
        None => (None, None),
    };
    Areas {
        header,
        procs: procs_r,
        tip,
        bolts: bolts_r,
        log,
        footer,
    }
}

fn block(title: String, focused: bool) -> Block<'static> {
    let style = if focused {
        Style::default()
            .fg(Color::Cyan)
            .add_modifier(Modifier::BOLD)
    } else {
        Style::default()
    };
    Block::bordered().title(title).border_style(style)
}

/// Draws the whole dashboard.
pub fn draw(f: &mut Frame<'_>, m: &Model) {
    let a = layout(f.area(), m.procs.len(), m.bolts.len());
    let paused = if m.paused { "  [PAUSED]" } else { "" };
    let header = format!("{}  up {:.0} s{paused}", m.title, m.uptime_s);
    f.render_widget(
        Paragraph::new(header).style(Style::default().add_modifier(Modifier::BOLD)),
        a.header,
    );
    draw_procs(f, a.procs, m);
    if let Some(r) = a.tip {
        draw_tip(f, r, m);
    }
    if let Some(r) = a.bolts {
        draw_bolts(f, r, m);
    }
    if let Some(r) = a.log {
        draw_log(f, r, m);
    }
    let keys = "q quit · p pause · tab/↑↓ focus · ↑↓ PgUp PgDn End scroll the log (focused)";
    f.render_widget(
        Paragraph::new(keys).style(Style::default().fg(Color::DarkGray)),
        a.footer,
    );
}

fn opt_ns(v: Option<u64>) -> String {
    v.map_or("-".into(), fmt_ns)
}

fn state_style(state: &str) -> Style {
    match state {
        "running" => Style::default().fg(Color::Green),
        "starting" | "pending" | "restarting" | "stale input" => Style::default().fg(Color::Yellow),
        _ => Style::default().fg(Color::Red).add_modifier(Modifier::BOLD),
    }
}

fn proc_cells(p: &ProcRow, wide: bool) -> Vec<Cell<'static>> {
    let mut c = vec![
        Cell::from(p.name.clone()),
        Cell::from(p.state).style(state_style(p.state)),
    ];
    if wide {
        c.push(Cell::from(p.pid.map_or("-".into(), |x| x.to_string())));
    }
    c.extend([
        Cell::from(p.restarts.to_string()),
        Cell::from(format!("{:.0}", p.rx_hz)),
        Cell::from(format!("{:.0}", p.tx_hz)),
        Cell::from(p.drops.to_string()),
    ]);
    if wide {
        c.push(Cell::from(p.invalid.to_string()));
    }
    c.push(Cell::from(p.lat_kind));
    if wide {
        c.push(Cell::from(opt_ns(p.p50_ns)));
    }
    c.extend([
        Cell::from(opt_ns(p.p99_ns)),
        Cell::from(opt_ns(p.p99_total_ns)),
        Cell::from(p.cpu_pct.map_or("-".into(), |x| format!("{x:.0}"))),
    ]);
    c
}

fn draw_procs(f: &mut Frame<'_>, r: Rect, m: &Model) {
    let wide = r.width >= WIDE;
    let (head, widths): (Vec<&str>, Vec<u16>) = if wide {
        (
            vec![
                "process",
                "state",
                "pid",
                "rst",
                "rx Hz",
                "tx Hz",
                "drops",
                "invalid",
                "latency of",
                "p50 0.1s",
                "p99 0.1s",
                "p99 all",
                "CPU %",
            ],
            vec![12, 11, 8, 4, 8, 8, 7, 7, 10, 9, 9, 9, 6],
        )
    } else {
        (
            vec![
                "process", "state", "rst", "rx Hz", "tx Hz", "drops", "lat of", "p99 .1s",
                "p99 all", "CPU%",
            ],
            vec![10, 11, 3, 5, 5, 5, 9, 8, 8, 4],
        )
    };
    let rows = m.procs.iter().map(|p| Row::new(proc_cells(p, wide)));
    let header = Row::new(head).style(Style::default().add_modifier(Modifier::UNDERLINED));
    let title = if wide {
        " processes (latency: p50/p99 of the last 0.1 s heartbeat window, p99 all since start; pacing lateness is not latency) "
    } else {
        " processes (p99 .1s: last heartbeat window; all: since start) "
    };
    let t = Table::new(rows, widths.into_iter().map(Constraint::Length))
        .header(header)
        .column_spacing(1)
        .block(block(title.into(), m.focus == Pane::Procs));
    f.render_widget(t, r);
}

fn fmt_mm(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or("-".into(), |x| format!("{x:+.3}"))
}

fn draw_tip(f: &mut Frame<'_>, r: Rect, m: &Model) {
    let t = &m.tip;
    let b = block(
        format!(" tip, last {:.0} s ", t.window_s),
        m.focus == Pane::Tip,
    );
    let inner = b.inner(r);
    f.render_widget(b, r);
    let truth = t
        .nrmse_pct
        .map_or(String::new(), |e| format!(" · vs truth NRMSE {e:.1} %"));
    let sigma = t.sigma_mm.filter(|x| x.is_finite());
    let lines = if inner.width < 70 {
        vec![
            Line::from(format!(
                "now {} σ {} mm",
                fmt_mm(t.last_mm),
                sigma.map_or("-".into(), |x| format!("{x:.3}"))
            )),
            Line::from(format!(
                "window peak {:.2} RMS {:.2} mm",
                t.peak_mm, t.rms_mm
            )),
        ]
    } else {
        vec![
            Line::from(format!(
                "now {} mm σ {} mm · window peak {:.3} RMS {:.3} mm",
                fmt_mm(t.last_mm),
                t.sigma_mm
                    .filter(|x| x.is_finite())
                    .map_or("-".into(), |x| format!("{x:.4}")),
                t.peak_mm,
                t.rms_mm
            )),
            Line::from(format!(
                "{} estimates · acq→est since start p50 {} p99 {}{truth}",
                t.estimates,
                fmt_ns(t.lat_p50_ns),
                fmt_ns(t.lat_p99_ns)
            )),
        ]
    };
    let text_h = (lines.len() as u16).min(inner.height);
    let [text, chart] =
        Layout::vertical([Constraint::Length(text_h), Constraint::Fill(1)]).areas(inner);
    f.render_widget(Paragraph::new(lines), text);
    if chart.height < 3 {
        return;
    }
    let ymax = t
        .est
        .iter()
        .chain(&t.truth)
        .fold(0.0f64, |a, &(_, y)| a.max(y.abs()))
        .max(1e-3)
        * 1.1;
    let mut sets = vec![
        Dataset::default()
            .name("estimate")
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::default().fg(Color::Cyan))
            .data(&t.est),
    ];
    if !t.truth.is_empty() {
        sets.push(
            Dataset::default()
                .name("truth")
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::default().fg(Color::Magenta))
                .data(&t.truth),
        );
    }
    let c = Chart::new(sets)
        .x_axis(
            Axis::default()
                .bounds([-t.window_s, 0.0])
                .labels([format!("-{:.0} s", t.window_s), "now".into()]),
        )
        .y_axis(Axis::default().bounds([-ymax, ymax]).labels([
            format!("{:.2}", -ymax),
            "mm".into(),
            format!("{ymax:.2}"),
        ]));
    f.render_widget(c, chart);
}

/// The colour of a light.
pub fn light_color(l: Light) -> Color {
    match l {
        Light::Green => Color::Green,
        Light::Yellow => Color::Yellow,
        Light::Red => Color::Red,
        Light::Invalid => Color::Magenta,
        Light::NoData | Light::Stale => Color::DarkGray,
    }
}

fn bolt_line(b: &BoltRow, wide: bool) -> Line<'static> {
    let c = light_color(b.light);
    let mut spans = vec![
        Span::styled("● ", Style::default().fg(c)),
        Span::raw(format!("{:>3} ", b.id)),
        Span::styled(
            if wide {
                format!("{:<13}", b.light.cue())
            } else {
                format!("{:<7}", b.light.short())
            },
            Style::default().fg(c).add_modifier(Modifier::BOLD),
        ),
    ];
    if b.torque.0.is_finite() {
        spans.push(Span::raw(format!(
            " {:4.1} [{:.0},{:.0}]",
            b.torque.0, b.torque.1, b.torque.2
        )));
    }
    if let Some(a) = b.age_s {
        spans.push(Span::raw(format!(" {a:.1}s")));
    }
    if wide && !b.history.is_empty() {
        let h: Vec<String> = b
            .history
            .iter()
            .rev()
            .take(3)
            .rev()
            .map(|(ago, l)| format!("{}@-{ago:.0}s", l.word()))
            .collect();
        spans.push(Span::styled(
            format!(" {}", h.join("→")),
            Style::default().fg(Color::DarkGray),
        ));
    }
    Line::from(spans)
}

fn draw_bolts(f: &mut Frame<'_>, r: Rect, m: &Model) {
    let wide = r.width >= 60;
    let title = if wide {
        " bolts: light, torque ft·lb [interval], age, changes "
    } else {
        " bolts ft·lb [interval] age "
    };
    let lines: Vec<Line> = m.bolts.iter().map(|b| bolt_line(b, wide)).collect();
    f.render_widget(
        Paragraph::new(lines).block(block(title.into(), m.focus == Pane::Bolts)),
        r,
    );
}

fn draw_log(f: &mut Frame<'_>, r: Rect, m: &Model) {
    let rows = r.height.saturating_sub(2) as usize;
    let lines: Vec<Line> = m
        .log
        .visible(rows)
        .map(|(t, loud)| {
            let s = if *loud {
                Style::default().fg(Color::Cyan)
            } else {
                Style::default()
            };
            Line::styled(t.clone(), s)
        })
        .collect();
    let title = if m.log.scroll > 0 {
        format!(" log (scrolled back {} lines; End follows) ", m.log.scroll)
    } else {
        " log: every process's output, timestamped ".into()
    };
    f.render_widget(
        Paragraph::new(lines).block(block(title, m.focus == Pane::Log)),
        r,
    );
}
