//! Where each of the network's parameters sits in one flat `f32` vector, and the copy to and
//! from burn's [`Berteam`] module.
//!
//! The order is burn's visiting order of the module (fields in declaration order: the
//! embedding, the encoder layers, the encoder norm, the positional projection, the decoder
//! layers, the decoder norm, the output layer); every `Linear` is its weight `[n_in][n_out]`
//! (row-major, burn's layout) then its bias, every `LayerNorm` its `gamma` then its `beta`.
//! Copying checks each tensor's shape against this layout, so a change in burn's order is an
//! error, not silently permuted weights.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::prelude::*;
use burn::tensor::TensorData;

use crate::model::{Berteam, BerteamConfig};

/// A linear layer `y = x·W + b`: offsets of `W` `[n_in][n_out]` and `b` `[n_out]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lin {
    /// Offset of the weight.
    pub w: usize,
    /// Offset of the bias.
    pub b: usize,
    /// Inputs.
    pub n_in: usize,
    /// Outputs.
    pub n_out: usize,
}

/// A layer norm: offsets of `gamma` and `beta` (`[d]` each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Norm {
    /// Offset of the scale.
    pub gamma: usize,
    /// Offset of the shift.
    pub beta: usize,
}

/// Multi-head attention: query, key, value and output projections (`d → d` each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attn {
    /// Query projection.
    pub q: Lin,
    /// Key projection.
    pub k: Lin,
    /// Value projection.
    pub v: Lin,
    /// Output projection.
    pub o: Lin,
}

/// An encoder layer: self-attention, feed-forward, two norms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EncoderLayer {
    /// Self-attention.
    pub attn: Attn,
    /// `d → d_ff`.
    pub ff_inner: Lin,
    /// `d_ff → d`.
    pub ff_outer: Lin,
    /// After the attention.
    pub norm_1: Norm,
    /// After the feed-forward.
    pub norm_2: Norm,
}

/// A decoder layer: self-attention, cross-attention, feed-forward, three norms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecoderLayer {
    /// Self-attention over the team.
    pub self_attn: Attn,
    /// Cross-attention to the encoded context.
    pub cross_attn: Attn,
    /// `d → d_ff`.
    pub ff_inner: Lin,
    /// `d_ff → d`.
    pub ff_outer: Lin,
    /// After the self-attention.
    pub norm_1: Norm,
    /// After the cross-attention.
    pub norm_2: Norm,
    /// After the feed-forward.
    pub norm_3: Norm,
}

/// The whole network's layout.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    /// Agents `N`.
    pub agents: usize,
    /// Model size `d`.
    pub d: usize,
    /// Attention heads.
    pub heads: usize,
    /// Feed-forward size.
    pub d_ff: usize,
    /// Offset of the token embedding `[N + 2][d]`.
    pub embedding: usize,
    /// Encoder layers.
    pub encoder: Vec<EncoderLayer>,
    /// The encoder's final norm.
    pub encoder_norm: Norm,
    /// The positional appender's `Linear(2d → d)`.
    pub positions: Lin,
    /// Decoder layers.
    pub decoder: Vec<DecoderLayer>,
    /// The decoder's final norm.
    pub decoder_norm: Norm,
    /// `Linear(d → N)`.
    pub output: Lin,
    /// Shapes of the tensors in order.
    pub shapes: Vec<Vec<usize>>,
    /// Parameters in all.
    pub len: usize,
}

/// Hands out offsets in order and records each tensor's shape.
struct Cursor {
    at: usize,
    shapes: Vec<Vec<usize>>,
}

impl Cursor {
    fn take(&mut self, shape: &[usize]) -> usize {
        let at = self.at;
        self.at += shape.iter().product::<usize>();
        self.shapes.push(shape.to_vec());
        at
    }

    fn lin(&mut self, n_in: usize, n_out: usize) -> Lin {
        let w = self.take(&[n_in, n_out]);
        let b = self.take(&[n_out]);
        Lin { w, b, n_in, n_out }
    }

    fn norm(&mut self, d: usize) -> Norm {
        let gamma = self.take(&[d]);
        let beta = self.take(&[d]);
        Norm { gamma, beta }
    }

    fn attn(&mut self, d: usize) -> Attn {
        Attn {
            q: self.lin(d, d),
            k: self.lin(d, d),
            v: self.lin(d, d),
            o: self.lin(d, d),
        }
    }
}

impl Layout {
    /// The layout of a network without the observation input (`config.observations` is
    /// `None`; the caller checks).
    pub fn new(config: &BerteamConfig) -> Self {
        let (d, f) = (config.d_model, config.d_ff);
        let mut c = Cursor {
            at: 0,
            shapes: Vec::new(),
        };
        let embedding = c.take(&[config.num_agents + 2, d]);
        let encoder = (0..config.encoder_layers)
            .map(|_| EncoderLayer {
                attn: c.attn(d),
                ff_inner: c.lin(d, f),
                ff_outer: c.lin(f, d),
                norm_1: c.norm(d),
                norm_2: c.norm(d),
            })
            .collect();
        let encoder_norm = c.norm(d);
        let positions = c.lin(2 * d, d);
        let decoder = (0..config.decoder_layers)
            .map(|_| DecoderLayer {
                self_attn: c.attn(d),
                cross_attn: c.attn(d),
                ff_inner: c.lin(d, f),
                ff_outer: c.lin(f, d),
                norm_1: c.norm(d),
                norm_2: c.norm(d),
                norm_3: c.norm(d),
            })
            .collect();
        let decoder_norm = c.norm(d);
        let output = c.lin(d, config.num_agents);
        Self {
            agents: config.num_agents,
            d,
            heads: config.n_heads,
            d_ff: f,
            embedding,
            encoder,
            encoder_norm,
            positions,
            decoder,
            decoder_norm,
            output,
            shapes: c.shapes,
            len: c.at,
        }
    }

    /// Every parameter of `model`, in this layout. Errors if the module's tensors do not
    /// have the layout's shapes, in order.
    pub fn read(&self, model: &Berteam) -> Result<Vec<f32>, String> {
        let mut reader = Reader {
            shapes: &self.shapes,
            params: Vec::with_capacity(self.len),
            next: 0,
            error: None,
        };
        model.visit(&mut reader);
        if let Some(e) = reader.error {
            return Err(e);
        }
        if reader.next != self.shapes.len() {
            return Err(format!(
                "the network has {} tensors, the layout {}",
                reader.next,
                self.shapes.len()
            ));
        }
        Ok(reader.params)
    }

    /// `model` with every parameter replaced by its value in `params` (same ids, devices and
    /// shapes). Panics if `params` is not of this layout (the caller's own vector).
    pub fn write(&self, model: Berteam, params: &[f32]) -> Berteam {
        assert_eq!(params.len(), self.len, "parameters of another layout");
        let mut writer = Writer {
            shapes: &self.shapes,
            params,
            at: 0,
            next: 0,
        };
        let model = model.map(&mut writer);
        assert_eq!(writer.next, self.shapes.len(), "the network changed shape");
        model
    }
}

struct Reader<'a> {
    shapes: &'a [Vec<usize>],
    params: Vec<f32>,
    next: usize,
    error: Option<String>,
}

impl ModuleVisitor for Reader<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if self.error.is_some() {
            return;
        }
        let tensor = param.val();
        let dims = tensor.dims().to_vec();
        match self.shapes.get(self.next) {
            Some(want) if *want == dims => {}
            want => {
                self.error = Some(format!(
                    "tensor {} has shape {dims:?}, the layout expects {want:?}",
                    self.next
                ));
                return;
            }
        }
        match tensor.into_data().convert::<f32>().try_into_vec::<f32>() {
            Ok(values) => self.params.extend_from_slice(&values),
            Err(e) => self.error = Some(format!("tensor {}: {e:?}", self.next)),
        }
        self.next += 1;
    }
}

struct Writer<'a> {
    shapes: &'a [Vec<usize>],
    params: &'a [f32],
    at: usize,
    next: usize,
}

impl ModuleMapper for Writer<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let shape = &self.shapes[self.next];
        let n: usize = shape.iter().product();
        let values = self.params[self.at..self.at + n].to_vec();
        self.at += n;
        self.next += 1;
        param.map(|t| {
            assert_eq!(t.dims().to_vec(), *shape, "tensor of another shape");
            let device = t.device();
            let require_grad = t.is_require_grad();
            let t = Tensor::from_data(TensorData::new(values, t.shape()), &device);
            if require_grad {
                t.require_grad()
            } else {
                t
            }
        })
    }
}
