//! `Nlp` for references and boxes, so a solver can borrow a problem
//! (`IpoptSolver<&mut P>`) or own a trait object (`IpoptSolver<Box<dyn Nlp + Send>>`).

use super::{Bounds, EvalResult, Nlp, NlpDims, Sparsity};

macro_rules! forward_nlp {
    () => {
        fn dims(&self) -> NlpDims {
            (**self).dims()
        }
        fn bounds(&self) -> Bounds {
            (**self).bounds()
        }
        fn initial_point(&self) -> Vec<f64> {
            (**self).initial_point()
        }
        fn objective(&mut self, x: &[f64], new_x: bool) -> EvalResult<f64> {
            (**self).objective(x, new_x)
        }
        fn gradient(&mut self, x: &[f64], new_x: bool, grad: &mut [f64]) -> EvalResult {
            (**self).gradient(x, new_x, grad)
        }
        fn constraints(&mut self, x: &[f64], new_x: bool, g: &mut [f64]) -> EvalResult {
            (**self).constraints(x, new_x, g)
        }
        fn jacobian_sparsity(&self) -> Sparsity {
            (**self).jacobian_sparsity()
        }
        fn jacobian_values(&mut self, x: &[f64], new_x: bool, values: &mut [f64]) -> EvalResult {
            (**self).jacobian_values(x, new_x, values)
        }
        fn hessian_sparsity(&self) -> Sparsity {
            (**self).hessian_sparsity()
        }
        fn hessian_values(
            &mut self,
            x: &[f64],
            new_x: bool,
            obj_factor: f64,
            lambda: &[f64],
            values: &mut [f64],
        ) -> EvalResult {
            (**self).hessian_values(x, new_x, obj_factor, lambda, values)
        }
    };
}

impl<T: Nlp + ?Sized> Nlp for &mut T {
    forward_nlp!();
}

impl<T: Nlp + ?Sized> Nlp for Box<T> {
    forward_nlp!();
}
