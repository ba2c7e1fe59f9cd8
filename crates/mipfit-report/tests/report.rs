//! The HTML report: self-contained, escaped, deterministic.

use mipfit_render::image::Image;
use mipfit_report::output::{encode_gif, encode_png_srgb8};
use mipfit_report::report::{render_html, Item, Plot, Report, Section, Series, Table};

fn sample() -> Report {
    let png = encode_png_srgb8(&Image::filled(4, 3, [0.5, 0.25, 0.125]));
    let gif = encode_gif(
        &[Image::filled(4, 3, [0.0; 3]), Image::filled(4, 3, [1.0; 3])],
        100,
    );
    Report {
        title: "mipfit <report> & more".into(),
        intro: vec!["Intro with <b>tags</b> & \"quotes\".".into()],
        sections: vec![
            Section {
                heading: "Images".into(),
                text: vec!["Paragraph one.".into()],
                items: vec![
                    Item::Image {
                        caption: "reference render".into(),
                        png: png.clone(),
                    },
                    Item::Image {
                        caption: "fitted render".into(),
                        png,
                    },
                    Item::Animation {
                        caption: "pan animation".into(),
                        bytes: gif,
                        mime: "image/gif",
                    },
                ],
            },
            Section {
                heading: "Error".into(),
                text: vec![],
                items: vec![
                    Item::Plot(Plot {
                        title: "RMSE per level".into(),
                        x_label: "level".into(),
                        y_label: "RMSE".into(),
                        log_y: false,
                        series: vec![
                            Series {
                                name: "fit".into(),
                                points: vec![(0.0, 0.1), (1.0, 0.2), (2.0, 0.15)],
                            },
                            Series {
                                name: "linear".into(),
                                points: vec![(0.0, 0.1), (1.0, 0.4), (2.0, f64::NAN), (3.0, 0.5)],
                            },
                        ],
                    }),
                    Item::Plot(Plot {
                        title: "Error (log)".into(),
                        x_label: "distance".into(),
                        y_label: "error".into(),
                        log_y: true,
                        series: vec![Series {
                            name: "toksvig".into(),
                            points: vec![(1.0, 1e-3), (2.0, 0.0), (3.0, 1e-1), (4.0, -1.0)],
                        }],
                    }),
                    Item::Table(Table {
                        caption: "quality table".into(),
                        header: vec!["method".into(), "RMSE".into()],
                        rows: vec![
                            vec!["fit".into(), "0.012".into()],
                            vec!["a<b".into(), "n/a".into()],
                        ],
                    }),
                ],
            },
        ],
    }
}

#[test]
fn html_is_self_contained_and_complete() {
    let html = render_html(&sample());
    assert!(html.starts_with("<!DOCTYPE html>"));
    for caption in [
        "reference render",
        "fitted render",
        "pan animation",
        "RMSE per level",
        "Error (log)",
        "quality table",
        "Paragraph one.",
        "Images",
        "Error",
        "fit",
        "linear",
        "toksvig",
        "level",
        "distance",
    ] {
        assert!(html.contains(caption), "missing {caption:?}");
    }
    assert_eq!(html.matches("<svg").count(), 2);
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 2);
    assert_eq!(html.matches("src=\"data:image/gif;base64,").count(), 1);
    // No external references.
    // (The SVG namespace is a name, not a reference.)
    assert!(!html
        .replace("http://www.w3.org/2000/svg", "")
        .contains("http"));
    assert!(!html.contains("<link"));
    assert!(!html.contains("<script"));
}

#[test]
fn text_is_escaped() {
    let html = render_html(&sample());
    assert!(html.contains("mipfit &lt;report&gt; &amp; more"));
    assert!(html.contains("Intro with &lt;b&gt;tags&lt;/b&gt; &amp; &quot;quotes&quot;."));
    assert!(!html.contains("<b>tags</b>"));
    assert!(html.contains("<td>a&lt;b</td>"));
    assert!(html.contains("<td class=\"num\">0.012</td>"));
}

#[test]
fn output_is_deterministic() {
    assert_eq!(render_html(&sample()), render_html(&sample()));
}

#[test]
fn degenerate_plots_do_not_panic() {
    let plots = [
        // Log axis and nothing drawable.
        Plot {
            log_y: true,
            series: vec![Series {
                name: "zeros".into(),
                points: vec![(0.0, 0.0), (1.0, 0.0)],
            }],
            ..Plot::default()
        },
        // No series at all.
        Plot::default(),
        // One point; infinities.
        Plot {
            series: vec![Series {
                name: "one".into(),
                points: vec![(2.0, 3.0), (f64::INFINITY, 1.0)],
            }],
            ..Plot::default()
        },
        // Many series: colours and markers cycle.
        Plot {
            log_y: true,
            series: (0..20)
                .map(|i| Series {
                    name: format!("s{i}"),
                    points: vec![(0.0, 1.0 + i as f64), (1.0, 2.0 + i as f64)],
                })
                .collect(),
            ..Plot::default()
        },
    ];
    for plot in plots {
        let html = render_html(&Report {
            title: "t".into(),
            intro: vec![],
            sections: vec![Section {
                heading: "h".into(),
                text: vec![],
                items: vec![Item::Plot(plot)],
            }],
        });
        assert_eq!(html.matches("<svg").count(), 1);
        assert!(!html.contains("plot failed"), "{html}");
    }
}
