//! A trained agent network as an ONNX file, for deployment outside this project (the paper's
//! next step: real UAVs, whose companion computers run ONNX Runtime or TensorRT).
//!
//! The graph computes exactly the native network's inference pass ([`crate::net::native`]):
//!
//! - inputs `image` `[batch, C, S, S]` (the environment's `dict` observation image, float32)
//!   and `vector` `[batch, V]` (the network's vector input, [`crate::net::features`]: built from
//!   the vector observation and the UAV's pose; JOINT: the team's stacked);
//! - each batch norm folded into a per-feature scale and shift (`Mul`, `Add`: `x · γ/σ +
//!   (β − μ γ/σ)`, libtorch's inference form);
//! - per image block `Conv` (same padding) → `Relu` → `MaxPool`; `Flatten` (NCHW order);
//!   per vector layer `Gemm` → `Relu`; `Concat`; the head's `Gemm`s, `Relu` between them;
//! - with a teammate embedding (`network.teammates = "deep-sets"` or `"attention"`, SPEC §9) `vector` is
//!   `[batch, V + M·B]`, `M` the other UAVs (any number: the second dimension is free): the
//!   own `V` floats take the vector path, the `M` blocks the embedding (`MatMul` → `Relu` per
//!   layer, times the presence flag, mean and max over the teammates), concatenated after it;
//!   with `"attention"` the mean is the attention pool (`Gemm` for the query from the own
//!   floats, `MatMul` for the scores, `Softmax` over the teammates);
//! - output `q_values` `[batch, outputs]`.
//!
//! The model's metadata (`metadata_props`) carries `firefront.config` (the whole training
//! config as TOML: method, UAV type, team, observation, network), `firefront.observation`
//! (the observation config as JSON), `firefront.method`, `firefront.uav`,
//! `firefront.trained_agents` and `firefront.vector_input` (what each vector entry is).
//!
//! ONNX files are protocol buffers; the handful of messages needed (ModelProto, GraphProto,
//! NodeProto, TensorProto, ValueInfoProto, AttributeProto) are written here by hand, field
//! numbers from onnx.proto, IR version 8 and opset 13.

use std::path::Path;

use crate::error::{LearnError, Result};
use crate::native_policy::NativeModel;
use crate::net::arch::{BatchNorm, Dense, TeamEncoder};
use crate::net::native::Weights;
use crate::net::native::batchnorm::EPS;

/// ONNX IR version written.
pub const IR_VERSION: u64 = 8;
/// Opset of the default domain written.
pub const OPSET: u64 = 13;

/// A protocol-buffer message being written.
#[derive(Default)]
struct Msg(Vec<u8>);

impl Msg {
    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.0.push((v as u8) | 0x80);
            v >>= 7;
        }
        self.0.push(v as u8);
    }

    fn key(&mut self, field: u32, wire: u8) {
        self.varint(((field as u64) << 3) | wire as u64);
    }

    /// A varint field (int32, int64, enum).
    fn int(&mut self, field: u32, v: i64) -> &mut Self {
        self.key(field, 0);
        self.varint(v as u64);
        self
    }

    /// A length-delimited field (bytes, string, message).
    fn bytes(&mut self, field: u32, b: &[u8]) -> &mut Self {
        self.key(field, 2);
        self.varint(b.len() as u64);
        self.0.extend_from_slice(b);
        self
    }

    fn str(&mut self, field: u32, s: &str) -> &mut Self {
        self.bytes(field, s.as_bytes())
    }

    fn msg(&mut self, field: u32, m: &Msg) -> &mut Self {
        self.bytes(field, &m.0)
    }
}

/// An attribute of a node.
enum Attr {
    Int(i64),
    Ints(Vec<i64>),
}

/// The graph being built: nodes, initializers, and fresh value names.
#[derive(Default)]
struct Graph {
    nodes: Vec<Msg>,
    inits: Vec<Msg>,
    /// Names of the int64 initializers written, each once.
    names: Vec<String>,
    next: usize,
}

impl Graph {
    /// A float32 initializer `name` of `dims` holding `data`.
    fn constant(&mut self, name: &str, dims: &[usize], data: &[f32]) -> String {
        let mut t = Msg::default();
        for &d in dims {
            t.int(1, d as i64);
        }
        t.int(2, 1).str(8, name); // data_type FLOAT
        let raw: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        t.bytes(9, &raw);
        self.inits.push(t);
        name.to_string()
    }

    /// A node `op(inputs)` with `attrs`; returns its (fresh) output name.
    fn node(&mut self, op: &str, inputs: &[&str], attrs: &[(&str, Attr)]) -> String {
        self.next += 1;
        let out = format!("{}_{}", op.to_lowercase(), self.next);
        self.node_to(op, inputs, attrs, &out);
        out
    }

    fn node_to(&mut self, op: &str, inputs: &[&str], attrs: &[(&str, Attr)], out: &str) {
        let mut n = Msg::default();
        for i in inputs {
            n.str(1, i);
        }
        n.str(2, out).str(3, out).str(4, op);
        for (name, a) in attrs {
            let mut m = Msg::default();
            m.str(1, name);
            match a {
                Attr::Int(v) => m.int(3, *v).int(20, 2),
                Attr::Ints(vs) => {
                    for &v in vs {
                        m.int(8, v);
                    }
                    m.int(20, 7)
                }
            };
            n.msg(5, &m);
        }
        self.nodes.push(n);
    }

    /// An int64 initializer `name` holding `data` (`[len]`): the shapes, axes and bounds that
    /// `Slice`, `Reshape`, `Pad` and `ReduceSum` take as inputs.
    fn ints(&mut self, name: &str, data: &[i64]) -> String {
        if self.names.iter().any(|n| n == name) {
            return name.to_string();
        }
        let mut t = Msg::default();
        t.int(1, data.len() as i64).int(2, 7).str(8, name); // data_type INT64
        let raw: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        t.bytes(9, &raw);
        self.inits.push(t);
        self.names.push(name.to_string());
        name.to_string()
    }

    /// The teammate embedding ([`crate::net::native::team`]) of the `vector` rows after their
    /// `v` own floats: the blocks `[batch, M, F + 1]`, each through the dense ReLU layers
    /// (`MatMul` on the last axis), times its presence flag; then the mean over the teammates
    /// present (the sum over `max(1, #present)`; or the attention pool) and the maximum. One
    /// zero block is padded on before pooling, so that a team of one (`M = 0`) pools to zeros as
    /// the native network does; it changes neither the sum nor the maximum (the features are ≥
    /// 0), and as an absent block it has no attention weight.
    fn team(&mut self, t: &TeamEncoder, w: &Weights, v: usize) -> (String, String) {
        let (f, b) = (t.features() as i64, t.block as i64);
        let (starts, ends, axes) =
            (self.ints("team.starts", &[v as i64]), self.ints("team.ends", &[i64::MAX]), self.ints("axis1", &[1]));
        let flat = self.node("Slice", &["vector", &starts, &ends, &axes], &[]);
        let shape = self.ints("team.shape", &[0, -1, b]);
        let blocks = self.node("Reshape", &[&flat, &shape], &[]);
        let axis2 = self.ints("axis2", &[2]);
        let (zero, f_end, b_end) =
            (self.ints("zero", &[0]), self.ints("team.features", &[f]), self.ints("team.block", &[b]));
        let mut x = self.node("Slice", &[&blocks, &zero, &f_end, &axis2], &[]);
        let present = self.node("Slice", &[&blocks, &f_end, &b_end, &axis2], &[]);
        let p = &w.params;
        for (l, d) in t.layers.iter().enumerate() {
            // `MatMul` takes W transposed: [n_in, n_out].
            let wt: Vec<f32> =
                (0..d.n_in * d.n_out).map(|k| p[d.weight + (k % d.n_out) * d.n_in + k / d.n_out]).collect();
            let wt = self.constant(&format!("team{l}.weight_t"), &[d.n_in, d.n_out], &wt);
            let bias = self.constant(&format!("team{l}.bias"), &[d.n_out], &p[d.bias..d.bias + d.n_out]);
            let y = self.node("MatMul", &[&x, &wt], &[]);
            let y = self.node("Add", &[&y, &bias], &[]);
            x = self.node("Relu", &[&y], &[]);
        }
        let masked = self.node("Mul", &[&x, &present], &[]);
        let pads = self.ints("team.pads", &[0, 0, 0, 0, 1, 0]);
        let padded = self.node("Pad", &[&masked, &pads], &[]);
        let padded_present = self.node("Pad", &[&present, &pads], &[]);
        let flat_axes = [("keepdims", Attr::Int(0))];
        let one = self.constant("one", &[1], &[1.0]);
        let pool = match &t.query {
            None => {
                let sum = self.node("ReduceSum", &[&padded, &axes], &flat_axes);
                let count = self.node("ReduceSum", &[&padded_present, &axes], &flat_axes);
                let count = self.node("Max", &[&count, &one], &[]);
                self.node("Div", &[&sum, &count], &[])
            }
            // Attention: q = A v + c from the own floats, scores e_j · q / √E (`MatMul` of the
            // blocks [batch, M + 1, E] with q [batch, E, 1]), an absent block's (the pad's too)
            // lowered by 1e30, softmax over the blocks, the weighted sum.
            Some(query) => {
                let (own_starts, own_ends) = (self.ints("own.starts", &[0]), self.ints("own.ends", &[v as i64]));
                let own = self.node("Slice", &["vector", &own_starts, &own_ends, &axes], &[]);
                let q = self.dense(&own, query, w, crate::net::arch::QUERY);
                let q = self.node("Unsqueeze", &[&q, &axis2], &[]);
                let scores = self.node("MatMul", &[&padded, &q], &[]);
                let scale = self.constant("team.scale", &[1], &[1.0 / (t.embed() as f32).sqrt()]);
                let scores = self.node("Mul", &[&scores, &scale], &[]);
                let absent = self.node("Sub", &[&padded_present, &one], &[]);
                let big = self.constant("team.absent", &[1], &[1e30]);
                let absent = self.node("Mul", &[&absent, &big], &[]);
                let scores = self.node("Add", &[&scores, &absent], &[]);
                let alpha = self.node("Softmax", &[&scores], &[("axis", Attr::Int(1))]);
                let weighted = self.node("Mul", &[&alpha, &padded], &[]);
                self.node("ReduceSum", &[&weighted, &axes], &flat_axes)
            }
        };
        let max = self.node("ReduceMax", &[&padded], &[("axes", Attr::Ints(vec![1])), ("keepdims", Attr::Int(0))]);
        (pool, max)
    }

    /// `x · α + s` per feature of a batch norm in inference mode; `dims` is the constants'
    /// broadcast shape (`[1, C, 1, 1]` or `[1, V]`).
    fn batch_norm(&mut self, x: &str, bn: &BatchNorm, w: &Weights, name: &str, dims: &[usize]) -> String {
        let (p, s) = (&w.params, &w.stats);
        let (mut alpha, mut shift) = (Vec::with_capacity(bn.n), Vec::with_capacity(bn.n));
        for c in 0..bn.n {
            // The native network's arithmetic (batchnorm.rs): α = γ / √(σ² + ε) in f32.
            let invstd = (1.0 / (s[bn.var + c] as f64 + EPS).sqrt()) as f32;
            let a = p[bn.weight + c] * invstd;
            alpha.push(a);
            shift.push(p[bn.bias + c] - s[bn.mean + c] * a);
        }
        let a = self.constant(&format!("{name}.scale"), dims, &alpha);
        let b = self.constant(&format!("{name}.shift"), dims, &shift);
        let y = self.node("Mul", &[x, &a], &[]);
        self.node("Add", &[&y, &b], &[])
    }

    /// `x Wᵀ + b` of a dense layer (with its ReLU).
    fn dense(&mut self, x: &str, d: &Dense, w: &Weights, name: &str) -> String {
        let p = &w.params;
        let wt =
            self.constant(&format!("{name}.weight"), &[d.n_out, d.n_in], &p[d.weight..d.weight + d.n_out * d.n_in]);
        let b = self.constant(&format!("{name}.bias"), &[d.n_out], &p[d.bias..d.bias + d.n_out]);
        let y = self.node("Gemm", &[x, &wt, &b], &[("transB", Attr::Int(1))]);
        if d.relu { self.node("Relu", &[&y], &[]) } else { y }
    }
}

/// A dimension of a graph input or output: a number, or a name (free, as `batch`).
enum Dim {
    Fixed(usize),
    Named(&'static str),
}

/// A graph input or output `name` of float32 `[batch, dims…]`.
fn value_info(name: &str, dims: &[Dim]) -> Msg {
    let mut shape = Msg::default();
    shape.msg(1, Msg::default().str(2, "batch"));
    for d in dims {
        match d {
            Dim::Fixed(n) => shape.msg(1, Msg::default().int(1, *n as i64)),
            Dim::Named(s) => shape.msg(1, Msg::default().str(2, s)),
        };
    }
    let mut tensor = Msg::default();
    tensor.int(1, 1).msg(2, &shape);
    let mut ty = Msg::default();
    ty.msg(1, &tensor);
    let mut v = Msg::default();
    v.str(1, name).msg(2, &ty);
    v
}

/// What each entry of the network's vector input is, in words (the `firefront.vector_input`
/// metadata).
fn vector_layout(model: &NativeModel) -> String {
    let i = model.input();
    let mut parts = vec![format!("{} own entries of the vector observation", i.own_len)];
    if i.pose_input {
        parts.push("x/H - 1/2, y/W - 1/2, cos(heading), sin(heading)".into());
    }
    if i.centre_input {
        parts.push("forest centre: distance / longer side, cos and sin of its bearing from the heading".into());
    }
    if i.link_count_input {
        parts
            .push(format!("the number of other UAVs the UAV reaches now / {}", crate::net::features::LINK_COUNT_SCALE));
    }
    if i.others > 0 {
        parts.push(format!("the {} nearest other UAVs' 4-number blocks, nearest first, zero-padded", i.others));
    }
    if let Some(t) = &model.arch().team {
        parts.push(format!(
            "then one {}-number block per other UAV (any number, in index order; the last number 1 if the UAV \
             reaches it, else the block is zeros): the teammate embedding's input",
            t.block
        ));
    }
    let joint = if model.config().method.parts().agents == crate::method::Agents::Joint {
        " (JOINT: the team's rows concatenated, images stacked as channels)"
    } else {
        ""
    };
    format!("{}{joint}; see firefront.policy.Policy.network_inputs", parts.join("; then "))
}

/// The ONNX file of agent network `agent` of `model` (0; INDI: the UAV's network).
pub fn export(model: &NativeModel, agent: usize) -> Result<Vec<u8>> {
    if model.members() > 1 {
        return Err(LearnError::config(
            "model",
            format!(
                "the model `{}` is an ensemble of {} models: export one member (its own model directory)",
                model.name(),
                model.members()
            ),
        ));
    }
    let nets = model.weights();
    let Some(w) = nets.get(agent) else {
        return Err(LearnError::config(
            "agent",
            format!(
                "the model `{}` has {} agent network(s): agent must be below {}",
                model.name(),
                nets.len(),
                nets.len()
            ),
        ));
    };
    let arch = model.arch();
    let (c, s, v) = (arch.shape.channels, arch.shape.size, arch.shape.vector_len);
    let mut g = Graph::default();
    let mut x = "image".to_string();
    if let Some(bn) = &arch.img_bn {
        x = g.batch_norm(&x, bn, w, "img_bn", &[1, c, 1, 1]);
    }
    let k = arch.kernel as i64;
    for (l, b) in arch.convs.iter().enumerate() {
        let weight = &w.params[b.weight..b.weight + b.c_out * b.c_in * arch.kernel * arch.kernel];
        let wt = g.constant(&format!("conv{l}.weight"), &[b.c_out, b.c_in, arch.kernel, arch.kernel], weight);
        let bias = g.constant(&format!("conv{l}.bias"), &[b.c_out], &w.params[b.bias..b.bias + b.c_out]);
        let pad = k / 2;
        let y = g.node(
            "Conv",
            &[&x, &wt, &bias],
            &[("kernel_shape", Attr::Ints(vec![k, k])), ("pads", Attr::Ints(vec![pad; 4]))],
        );
        x = g.node("Relu", &[&y], &[]);
        if arch.pool > 1 {
            let p = arch.pool as i64;
            x = g.node(
                "MaxPool",
                &[&x],
                &[("kernel_shape", Attr::Ints(vec![p, p])), ("strides", Attr::Ints(vec![p, p]))],
            );
        }
    }
    let img = g.node("Flatten", &[&x], &[("axis", Attr::Int(1))]);
    // With a teammate embedding the rows are the own V floats, then one block per teammate.
    let mut y = match arch.team {
        Some(_) => {
            let (starts, ends, axes) =
                (g.ints("own.starts", &[0]), g.ints("own.ends", &[v as i64]), g.ints("axis1", &[1]));
            g.node("Slice", &["vector", &starts, &ends, &axes], &[])
        }
        None => "vector".to_string(),
    };
    if let Some(bn) = &arch.vec_bn {
        y = g.batch_norm(&y, bn, w, "vec_bn", &[1, v]);
    }
    for (l, d) in arch.vec.iter().enumerate() {
        y = g.dense(&y, d, w, &format!("vec{l}"));
    }
    let mut h = match &arch.team {
        Some(t) => {
            let (mean, max) = g.team(t, w, v);
            g.node("Concat", &[&img, &y, &mean, &max], &[("axis", Attr::Int(1))])
        }
        None => g.node("Concat", &[&img, &y], &[("axis", Attr::Int(1))]),
    };
    let last = arch.head.len() - 1;
    for (l, d) in arch.head.iter().enumerate() {
        let name = if l == last { "out".to_string() } else { format!("head{l}") };
        h = g.dense(&h, d, w, &name);
    }
    g.node_to("Identity", &[&h], &[], "q_values");

    let mut graph = Msg::default();
    for n in &g.nodes {
        graph.msg(1, n);
    }
    graph.str(2, &format!("firefront {}", model.name()));
    for t in &g.inits {
        graph.msg(5, t);
    }
    graph.msg(11, &value_info("image", &[Dim::Fixed(c), Dim::Fixed(s), Dim::Fixed(s)]));
    // With a teammate embedding as long as the team makes it: V + (N − 1) blocks.
    let vector = if arch.team.is_some() { Dim::Named("vector") } else { Dim::Fixed(v) };
    graph.msg(11, &value_info("vector", &[vector]));
    graph.msg(12, &value_info("q_values", &[Dim::Fixed(arch.shape.n_actions)]));

    let cfg = model.config();
    let observation = serde_json::to_string(&cfg.env.observation).expect("an observation config serialises");
    let meta = [
        ("firefront.config", cfg.to_toml()),
        ("firefront.observation", observation),
        ("firefront.method", cfg.method.name().to_string()),
        ("firefront.uav", cfg.env.uav.kind.to_string()),
        ("firefront.trained_agents", cfg.env.uav.agents.to_string()),
        ("firefront.agent_network", agent.to_string()),
        ("firefront.vector_input", vector_layout(model)),
    ];
    let mut m = Msg::default();
    m.int(1, IR_VERSION as i64).str(2, "firefront").str(3, env!("CARGO_PKG_VERSION"));
    m.msg(7, &graph);
    m.msg(8, Msg::default().str(1, "").int(2, OPSET as i64));
    for (key, value) in meta {
        m.msg(14, Msg::default().str(1, key).str(2, &value));
    }
    Ok(m.0)
}

/// Writes the ONNX file of agent network `agent` of `model` to `path`.
pub fn write(model: &NativeModel, agent: usize, path: &Path) -> Result<()> {
    let bytes = export(model, agent)?;
    std::fs::write(path, bytes).map_err(LearnError::io(path))
}
