// A model without inputs: the error is at the model's name.
rcbf::rcbf_model! {
    pub model NoInput {
        state v;
        f = [-v];
        g = [[]];
        barrier b = 1 - v, alpha(h) = h;
    }
}

fn main() {}
