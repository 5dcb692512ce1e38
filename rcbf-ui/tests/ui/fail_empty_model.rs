// An empty model: everything that is missing is reported, at the model's name.
rcbf::rcbf_model! {
    pub model Empty {}
}

fn main() {}
