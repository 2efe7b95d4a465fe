//! The board's serial port: the CMSDK APB UART of mps2-an386, or (feature `ast1030`) the 16550 of
//! the AST1030's UART5.
#[cfg(not(feature = "ast1030"))]
#[path = "uart_cmsdk.rs"]
mod imp;
#[cfg(feature = "ast1030")]
#[path = "uart_16550.rs"]
mod imp;
pub use imp::*;
